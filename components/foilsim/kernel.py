"""The core's compiled kernel ``foilsim._kernel`` (``_kernel.c``): the plant's equations of
motion and RK4 (foilsim.plant) and the wave sums (foilsim.waves).

It is the one implementation of these computations, so foilsim cannot run without it: importing
this module raises ImportError, saying how to build it, when the extension is missing or was
built from another version of ``_kernel.c`` (its recorded source sha256 differs from the source
next to it). ``make venv`` builds it (``python -m foilcosim.nativebuild``), as do ``make fmus``
and every target that needs the venv. The parameter layouts are checked where they are packed
(foilsim.plant: ``KERNEL.COEFFICIENTS`` and ``KERNEL.SETTINGS`` against the dataclass fields).

The extension is built on the stable ABI (``_kernel.abi3.so``, CPython >= 3.10), where no
buffer protocol exists: its array arguments are the bytes of contiguous native float64 values,
``bytes`` or ``bytearray`` for an input (:func:`doubles`) and a ``bytearray`` for an output
(:func:`out_doubles`, with a numpy view of it), so the values pass unchanged, bit for bit.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

__all__ = ["KERNEL", "doubles", "out_doubles"]


def doubles(values) -> bytes:
    """``values`` as the kernel reads an input array: the bytes of their contiguous float64
    values (native order; a copy, made once per fixed array by the callers)."""
    return np.ascontiguousarray(values, dtype=np.float64).tobytes()


def out_doubles(count: int) -> tuple[bytearray, np.ndarray]:
    """An output array of ``count`` float64 values for the kernel: (the bytearray the kernel
    writes, the numpy array that views it)."""
    buffer = bytearray(8 * count)
    return buffer, np.frombuffer(buffer, dtype=np.float64)

_BUILD = ("build it with `make venv` (or `python -m foilcosim.nativebuild` from the repository "
          "root, with PYTHONPATH=harness); it needs a C compiler and the Python headers")

try:
    from foilsim import _kernel as KERNEL
except ImportError as exc:
    raise ImportError(
        f"foilsim: the compiled kernel foilsim._kernel (components/foilsim/_kernel.c) is not "
        f"built for this interpreter: {_BUILD} ({exc})"
    ) from exc

_SOURCE = Path(__file__).with_name("_kernel.c")
if _SOURCE.exists():  # the FMUs carry the source too; an installed wheel may not
    _now = hashlib.sha256(_SOURCE.read_bytes()).hexdigest()
    if KERNEL.SOURCE_SHA256 != _now:
        raise ImportError(
            f"foilsim: the compiled kernel {KERNEL.__file__} was built from another version of "
            f"{_SOURCE} (source sha256 {KERNEL.SOURCE_SHA256[:12] or '?'}, now {_now[:12]}): "
            f"{_BUILD}"
        )
