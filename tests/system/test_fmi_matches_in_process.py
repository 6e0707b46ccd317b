"""The full system through the real FMUs and our master equals the in-process loop, bit for bit.

Both run the same core objects in the same sequence (Gauss-Seidel order reference -> plant ->
observer -> controller -> actuator, docs/decisions.md), so any difference would be an adapter
bug: a parameter mapped wrongly, a lost digit in a start value, a time computed differently.
"""

from pathlib import Path

import numpy as np
import pytest

from foilcosim.master import MasterOptions, simulate
from foilcosim.system import CONTROLLERS, closed_loop
from foilsim.closed_loop import LoopOptions, run_closed_loop

pytestmark = pytest.mark.fmu
SIGNALS = {
    "plant.z": "z", "plant.theta": "theta", "plant.dist_z": "dist_z",
    "observer.dhat_z": "dhat_z", "observer.dhat_theta": "dhat_theta",
    "controller.cmd_fore": "cmd_fore", "controller.cmd_aft": "cmd_aft",
    "controller.s_z": "s_z", "controller.gain_hat": "gain_hat",
    "actuator.flap_fore": "flap_fore", "actuator.flap_aft": "flap_aft",
}


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_fmi_run_equals_in_process_loop(fmu_dir, kind):
    stop = 2.0
    system = closed_loop(kind, fmu_dir)
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    record = tuple(n for n in SIGNALS if n.split(".")[1] in ("dist_z", "s_z", "gain_hat"))
    fmi = simulate(system, fmus, MasterOptions(record=record), stop_time=stop)
    ref = run_closed_loop(LoopOptions(controller=kind, stop_time=stop))
    assert np.array_equal(fmi["time"], ref["time"])
    for fmi_name, ref_name in SIGNALS.items():
        np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_every_fmu_runs_at_a_1ms_macro_step(fmu_dir, kind):
    # DESIGN section 8: every FMU must also run correctly at a 1 ms macro step (the plant then
    # takes one RK4 step per communication step; the fractional memories sample at 1 ms).
    stop, step = 0.5, 0.001
    system = closed_loop(kind, fmu_dir)
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    fmi = simulate(system, fmus, MasterOptions(step_size=step), stop_time=stop)
    ref = run_closed_loop(LoopOptions(controller=kind, stop_time=stop, step=step))
    assert fmi["time"].size == 501
    for fmi_name, ref_name in SIGNALS.items():
        if fmi_name in fmi:
            np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)
