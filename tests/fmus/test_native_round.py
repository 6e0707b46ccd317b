"""The master's C Gauss-Seidel round (foilcosim.gsround) against its Python round.

Both make the same FMI calls with the same arguments in the same order, so every recorded
signal must be the same bits, and a failing call must raise the same SimulationError.
"""

from pathlib import Path

import numpy as np
import pytest

from foilcosim import gsround
from foilcosim.master import Master, MasterOptions, SimulationError
from foilcosim.observers import MemoryRecorder
from foilcosim.system import closed_loop

pytestmark = pytest.mark.fmu


def _run(fmu_dir: Path, native: bool, monkeypatch, overrides=None, stop=0.5):
    system = closed_loop("afontsmc", fmu_dir)
    fmus = {c.source: fmu_dir / Path(c.source).name for c in system.components}
    with monkeypatch.context() as patch:
        if not native:
            patch.setattr(gsround, "_function", lambda: None)
        master = Master(system, fmus, MasterOptions(overrides=overrides or {}))
        recorder = MemoryRecorder()
        try:
            master.setup()
            master.initialize()
            try:
                master.run(stop, [recorder])
                error = None
            except SimulationError as exc:
                error = exc
            used = getattr(master._ordering, "_native", None) is not None
        finally:
            master.terminate()
    return recorder.result(), error, used


def test_c_round_is_bit_identical_to_python_round(fmu_dir, monkeypatch):
    if gsround._function() is None:
        pytest.skip("no C compiler: the master has only its Python round")
    c_data, c_err, c_used = _run(fmu_dir, True, monkeypatch)
    py_data, py_err, py_used = _run(fmu_dir, False, monkeypatch)
    assert (c_used, py_used) == (True, False)
    assert c_err is None and py_err is None
    assert c_data.dtype.names == py_data.dtype.names and len(c_data) == 101
    for name in c_data.dtype.names:  # bit for bit: the same calls on the same values
        assert np.array_equal(c_data[name].view(np.uint64), py_data[name].view(np.uint64)), name


def test_c_round_reports_a_failing_step_like_the_python_round(fmu_dir, monkeypatch):
    """A plant that leaves its limits (pitch beyond max_pitch) refuses a doStep (fmi2Discard)."""
    if gsround._function() is None:
        pytest.skip("no C compiler: the master has only its Python round")
    overrides = {"plant.theta0": 0.3, "plant.max_pitch": 0.05}
    c_data, c_err, _ = _run(fmu_dir, True, monkeypatch, overrides)
    py_data, py_err, _ = _run(fmu_dir, False, monkeypatch, overrides)
    assert isinstance(c_err, SimulationError) and isinstance(py_err, SimulationError)
    assert str(c_err) == str(py_err)
    assert (c_err.component, c_err.function, c_err.time) == (
        py_err.component, py_err.function, py_err.time)
    assert len(c_data) == len(py_data)
    for name in c_data.dtype.names:
        assert np.array_equal(c_data[name].view(np.uint64), py_data[name].view(np.uint64)), name
