"""FlapActuator FMU class in-process: the two excess outputs (servo and position saturation)."""

import math

import pytest
from flap_actuator import FlapActuator
from slave_factory import initialized

H = 0.005
DEG = math.pi / 180.0


def make(**params):
    return initialized(FlapActuator, "a", **params)


@pytest.mark.parametrize("cmd", [(0.2, -0.3), (1.0, -1.2), (-0.9, 0.5)])
def test_ideal_servo_publishes_equal_excesses(cmd):
    slave = make()
    slave.cmd_fore, slave.cmd_aft = cmd
    slave.refresh_outputs()  # direct feedthrough: outputs follow the command
    lim = 45 * DEG
    want = [min(max(c, -lim), lim) - c for c in cmd]
    assert [slave.limit_excess_fore, slave.limit_excess_aft] == want
    assert [slave.excess_fore, slave.excess_aft] == want
    assert slave.do_step(0.0, H)
    assert [slave.limit_excess_fore, slave.limit_excess_aft] == want
    assert [slave.excess_fore, slave.excess_aft] == want


def test_rate_limited_servo_publishes_the_position_excess_of_the_held_command():
    slave = make(rate_limit=30 * DEG, time_constant=0.05)
    slave.cmd_fore, slave.cmd_aft = 1.0, 0.1
    assert slave.do_step(0.0, H)
    assert [slave.limit_excess_fore, slave.limit_excess_aft] == [45 * DEG - 1.0, 0.0]
    assert slave.excess_fore == pytest.approx(30 * DEG * H - 1.0, rel=1e-12)  # the ramp
    assert slave.excess_aft < -0.09  # lag: applied far from the command inside the limits
