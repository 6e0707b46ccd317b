"""The same bytes whichever CPU kernels OpenBLAS and numpy pick (tests/cpu_kernels.py).

Each environment of :func:`cpu_kernels.environments` runs the closed loop of every pinned case
of tests/unit/test_closed_loop_regression.py (0.5 s: the wave forcing, the plant's kernel, the
sensor, the observer, the three controllers and their variants, the actuator, full and bounded
fractional memory) and prints the sha256 of all recorded signals; every digest must equal the
default one. The C library's transcendental functions are the same library in every run here, so
any difference is ours: an order of operations left to a library.
"""

from __future__ import annotations

import pytest
from cpu_kernels import other_environments, run_under

SCRIPT = """
import hashlib, sys
from dataclasses import replace
import numpy as np
sys.path.insert(0, "tests/unit")
from test_closed_loop_regression import cases
from foilsim.closed_loop import RESULT_KEYS, run_closed_loop
digest = hashlib.sha256()
for name, opt in sorted(cases().items()):
    result = run_closed_loop(replace(opt, stop_time=0.5))
    for key in RESULT_KEYS:
        digest.update(np.ascontiguousarray(result[key], dtype="<f8").tobytes())
print(digest.hexdigest())
"""


@pytest.fixture(scope="module")
def default_digest() -> str:
    return run_under(SCRIPT, {})


@pytest.mark.parametrize("label", other_environments())
def test_closed_loop_bytes_do_not_depend_on_cpu_kernels(label, default_digest):
    assert run_under(SCRIPT, other_environments()[label]) == default_digest, label
