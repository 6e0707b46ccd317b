"""ControllerGains.feedforward: False removes the observer estimate from the command only.

Exact comparisons (no tolerance) where the law makes two runs perform the same floating-point
operations: with the switch off, d_hat must not enter the command, so the command equals the
one computed with d_hat = 0 in the command path (x - 0.0 == x in IEEE arithmetic).
"""

import numpy as np
import pytest

from foilsim.controllers import (
    AdaptiveGains,
    ControllerGains,
    FotsmcGains,
    make_controller,
)

OFF = ControllerGains(feedforward=False)


def _inputs(rng, n):
    for _ in range(n):
        yield (
            tuple(rng.normal(0, [0.05, 0.01]).tolist()), tuple(rng.normal(0, [0.1, 0.02]).tolist()),
            (0.0, 0.0), (0.0, 0.0), (0.0, 0.0),
            tuple(rng.normal(0, [2.0, 0.2]).tolist()), (0.0, 0.0),
        )


def _run(ctrl, seq, zero_dhat=False):
    out = []
    for x1, x2, xd, xdd, xddd, dh, ex in seq:
        o = ctrl.step(x1, x2, xd, xdd, xddd, (0.0, 0.0) if zero_dhat else dh, ex)
        out.append((o.cmd.tolist(), o.s.tolist()))
    return out


def test_feedforward_is_a_boolean():
    with pytest.raises(ValueError, match="ControllerGains.feedforward"):
        ControllerGains(feedforward=1)


@pytest.mark.parametrize("variant", [0, 1])
def test_fotsmc_without_feedforward_equals_zero_dhat_in_the_command(variant):
    seq = list(_inputs(np.random.default_rng(1), 50))
    # variant 1 has lambda d_hat in S as well: lam = 0 isolates the command path
    adaptive = AdaptiveGains(lam=0.0)
    off = make_controller("fotsmc", common=OFF, fotsmc=FotsmcGains(variant), adaptive=adaptive)
    ref = make_controller("fotsmc", fotsmc=FotsmcGains(variant), adaptive=adaptive)
    assert _run(off, seq) == _run(ref, seq, zero_dhat=True)
    on = make_controller("fotsmc", fotsmc=FotsmcGains(variant), adaptive=adaptive)
    assert _run(on, seq) != _run(off, seq)  # the switch does something


def test_afontsmc_without_feedforward_keeps_lambda_dhat_in_the_surface():
    seq = list(_inputs(np.random.default_rng(2), 50))
    off = _run(make_controller("afontsmc", common=OFF), seq)
    on = _run(make_controller("afontsmc"), seq)
    # lam = 0: d_hat enters only the command, so off == on with d_hat = 0
    lam0 = AdaptiveGains(lam=0.0)
    assert (_run(make_controller("afontsmc", common=OFF, adaptive=lam0), seq)
            == _run(make_controller("afontsmc", adaptive=lam0), seq, zero_dhat=True))
    # default lam: the first step's S (before any feedback of the command) is the same, with
    # lambda d_hat in it; the commands differ by B^-1 d_hat
    assert off[0][1] == on[0][1]
    assert off[0][0] != on[0][0]


def test_tsmc_ignores_feedforward():
    seq = list(_inputs(np.random.default_rng(3), 30))
    for variant in (0, 1):
        from foilsim.controllers import TsmcGains

        off = make_controller("tsmc", common=OFF, tsmc=TsmcGains(variant))
        on = make_controller("tsmc", tsmc=TsmcGains(variant))
        assert _run(off, seq) == _run(on, seq)
