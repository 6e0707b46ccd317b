"""Run our SSP archives in a third-party engine, for comparison with our master.

libcosim (Open Simulation Platform) through libcosimpy: ``run_libcosim(archive, stop, record)``
loads the archive as libcosim does (SSP 1.0, parameter sets, the OSP FixedStepAlgorithm step),
steps it with libcosim's fixed-step algorithm and samples the requested ``component.variable``
Reals after every macro step, on the same integer time grid t_k = k h as our master. libcosim's
algorithm exchanges values after each step (Jacobi-like) and does not resolve direct
feedthrough within a communication point, so its loop has one extra macro step of delay through
the flap actuator compared with ours (docs/decisions.md). libcosimpy is an optional dependency
(the ``engines`` extra; a manylinux x86_64 wheel for CPython 3.11-3.14).
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from foilcosim.ssd import read_ssp

NANOSECONDS = 1_000_000_000


def _value_references(fmu_bytes: bytes) -> dict[str, int]:
    with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as fmu:
        md = ElementTree.fromstring(fmu.read("modelDescription.xml"))
    return {v.get("name"): int(v.get("valueReference")) for v in md.iter("ScalarVariable")}


def run_libcosim(archive: str | Path, stop: float, record: tuple[str, ...]) -> dict:
    """Simulate ``archive`` (.ssp) in libcosim to ``stop`` [s]; return time and recorded arrays.

    Raises
    ------
    ImportError
        When libcosimpy is not installed.
    RuntimeError
        When libcosim cannot load the archive or a step fails (libcosim's last error attached).
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    archive = Path(archive).resolve()
    system = read_ssp(archive)
    h = system.experiment.step_size
    n_steps = round(stop / h)
    execution = CosimExecution.from_ssp_file(str(archive))
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    plan = []  # (column, slave index, value reference)
    with zipfile.ZipFile(archive) as ssp:
        refs = {c.name: _value_references(ssp.read(c.source)) for c in system.components}
    for name in record:
        comp, var = name.split(".", 1)
        plan.append((name, index[comp], refs[comp][var]))
    rows = np.empty((n_steps + 1, len(plan)))

    def sample(k):
        for j, (_, slave, vr) in enumerate(plan):
            rows[k, j] = observer.last_real_values(slave, [vr])[0]

    if not execution.step(1):
        raise RuntimeError(f"libcosim: first step of {archive.name} failed")
    # libcosim initializes during its first step; our t0 sample is the initial state, so the
    # comparison starts at t_1 on both sides (the row for t0 is left as NaN).
    rows[0] = np.nan
    sample(1)
    for k in range(2, n_steps + 1):
        if not execution.step(1):
            raise RuntimeError(f"libcosim: step {k} (t = {k * h} s) of {archive.name} failed")
        sample(k)
    status = execution.status()
    return {"time": np.arange(n_steps + 1) * h, "final_time": status.current_time / NANOSECONDS,
            **{name: rows[:, j] for j, (name, _, _) in enumerate(plan)}}
