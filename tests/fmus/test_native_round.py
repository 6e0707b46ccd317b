"""The master's C round (foilcosim.master.fmiround) against a plain Python oracle of the same program.

The oracle below runs an ordering's ``program`` (set / step / get per slave) through fmpy's own
checked wrappers (``FMU2Slave.setReal``, ``doStep``, ``getReal``, ...), one call at a time, as
the module docstring of foilcosim.master.fmiround states it. Both make the same FMI calls with the same
arguments in the same order, so every recorded signal must be the same bits (no tolerance: only
the caller differs), and a failing call must raise the same SimulationError.
"""

from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from foilcosim.master import Master, MasterOptions, SimulationError
from foilcosim.master.errors import call_failure
from foilcosim.observers import MemoryRecorder
from foilcosim.system import closed_loop

pytestmark = pytest.mark.fmu


class PythonRound:
    """The test oracle: the program's calls through fmpy's wrappers (a status above warning
    raises FMICallException there)."""

    def __init__(self, program):
        self.program = program

    def run(self, t, h):
        for operation, sl in self.program:
            try:
                getattr(self, operation)(sl, t, h)
            except FMICallException as exc:
                raise call_failure(sl, t, exc) from None

    @staticmethod
    def set(sl, t, h):
        sig, fmu = sl.signals, sl.fmu
        if sl.n_in_real:
            x = sig[sl.in_real_src]
            if sl.in_real_scale is not None:
                x = x * sl.in_real_scale[0] + sl.in_real_scale[1]
            fmu.setReal(list(sl.in_real_vr)[: sl.n_in_real], x.tolist())
        if sl.n_in_int:
            vals = [m.get(int(v), int(v)) for m, v in zip(sl.in_int_map, sig[sl.in_int_src],
                                                          strict=True)]
            fmu.setInteger(list(sl.in_int_vr)[: sl.n_in_int], vals)
        if sl.n_in_bool:
            vals = [bool(m.get(bool(v), bool(v))) for m, v in zip(sl.in_bool_map,
                                                                  sig[sl.in_bool_src],
                                                                  strict=True)]
            fmu.setBoolean(list(sl.in_bool_vr)[: sl.n_in_bool], vals)

    @staticmethod
    def step(sl, t, h):
        sl.fmu.doStep(t, h)

    @staticmethod
    def get(sl, t, h):
        sig, fmu, at = sl.signals, sl.fmu, sl.out_start
        if sl.n_out_real:
            sig[at:at + sl.n_out_real] = fmu.getReal(list(sl.out_real_vr)[: sl.n_out_real])
        if sl.n_out_int:
            sig[sl.out_int_slice] = fmu.getInteger(list(sl.out_int_vr)[: sl.n_out_int])
        if sl.n_out_bool:
            sig[sl.out_bool_slice] = fmu.getBoolean(list(sl.out_bool_vr)[: sl.n_out_bool])


def _run(fmu_dir: Path, oracle: bool, ordering="gauss-seidel", overrides=None, stop=0.5):
    system = closed_loop("afontsmc", fmu_dir)
    fmus = {c.source: fmu_dir / Path(c.source).name for c in system.components}
    master = Master(system, fmus, MasterOptions(ordering=ordering, overrides=overrides or {}))
    recorder = MemoryRecorder()
    try:
        master.setup()
        if oracle:
            master._ordering._round = PythonRound(master._ordering.program)
        master.initialize()
        try:
            master.run(stop, [recorder])
            error = None
        except SimulationError as exc:
            error = exc
    finally:
        master.terminate()
    return recorder.result(), error


@pytest.mark.parametrize("ordering", ["gauss-seidel", "jacobi"])
def test_c_round_is_bit_identical_to_the_python_oracle(fmu_dir, ordering):
    c_data, c_err = _run(fmu_dir, False, ordering)
    py_data, py_err = _run(fmu_dir, True, ordering)
    assert c_err is None and py_err is None
    assert c_data.dtype.names == py_data.dtype.names and len(c_data) == 101
    for name in c_data.dtype.names:  # bit for bit: the same calls on the same values
        assert np.array_equal(c_data[name].view(np.uint64), py_data[name].view(np.uint64)), name


def test_c_round_reports_a_failing_step_like_the_oracle(fmu_dir):
    """A plant that leaves its limits (pitch beyond max_pitch) refuses a doStep (fmi2Discard)."""
    overrides = {"plant.theta0": 0.3, "plant.max_pitch": 0.05}
    c_data, c_err = _run(fmu_dir, False, overrides=overrides)
    py_data, py_err = _run(fmu_dir, True, overrides=overrides)
    assert isinstance(c_err, SimulationError) and isinstance(py_err, SimulationError)
    assert str(c_err) == str(py_err)
    assert (c_err.component, c_err.function, c_err.time) == (
        py_err.component, py_err.function, py_err.time)
    assert len(c_data) == len(py_data)
    for name in c_data.dtype.names:
        assert np.array_equal(c_data[name].view(np.uint64), py_data[name].view(np.uint64)), name
