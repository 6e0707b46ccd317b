"""The fidelity options through the real FMUs and our master equal the in-process loop, bit for bit.

AFONTSMC with the position-saturation excess (the actuator's limit_excess_* wired to the
controller), the per-channel zone rule and eq 24's demand without the lambda d_hat difference,
behind a rate-limited, lagging servo with a 5 deg stop (both excesses non-zero and different):
a port wired wrongly or an option mapped wrongly would show as a difference.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from foilcosim.master import MasterOptions, simulate
from foilcosim.system import closed_loop
from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.controllers import AdaptiveGains, AntiWindupGains, ControllerGains

pytestmark = pytest.mark.fmu
DEG = math.pi / 180.0
SIGNALS = {"controller.cmd_fore": "cmd_fore", "controller.cmd_aft": "cmd_aft",
           "actuator.flap_fore": "flap_fore", "actuator.flap_aft": "flap_aft",
           "plant.z": "z", "plant.theta": "theta"}


def test_fidelity_options_fmi_equals_in_process(fmu_dir):
    stop, lim, rate, lag = 2.0, 5 * DEG, 30 * DEG, 0.05
    params = {
        "actuator": {"limit_fore": lim, "limit_aft": lim, "rate_limit": rate,
                     "time_constant": lag},
        "controller": {"antiwindup_excess": 1, "zone_rule": 1, "dhat_rate_term": False},
        "plant": {"z0": 0.2},
    }
    system = closed_loop("afontsmc", fmu_dir, parameters=params)
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    fmi = simulate(system, fmus, MasterOptions(), stop_time=stop)
    opt = LoopOptions(controller="afontsmc", stop_time=stop, flap_limit=lim, rate_limit=rate,
                      time_constant=lag, z0=0.2, common=ControllerGains(zone_rule="terminal"),
                      adaptive=AdaptiveGains(dhat_rate=False),
                      antiwindup=AntiWindupGains(excess="position"))
    ref = run_closed_loop(opt)
    assert np.any(np.abs(ref["cmd_aft"]) > lim)  # the stop is reached: position excess != 0
    for fmi_name, ref_name in SIGNALS.items():
        np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)
    # and the options act: the default loop differs
    base = run_closed_loop(LoopOptions(controller="afontsmc", stop_time=stop, flap_limit=lim,
                                       rate_limit=rate, time_constant=lag, z0=0.2))
    assert not np.array_equal(base["cmd_fore"], ref["cmd_fore"])
