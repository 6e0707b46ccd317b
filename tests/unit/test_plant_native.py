"""The plant's C kernel (foilsim._kernel, components/foilsim/_kernel.c) against a plain Python
RK4 of the same equations (the oracle below), and its determinism on one machine.

The kernel is the plant's only implementation of the equations of motion, the RK4, the lumped
disturbance and the nominal model; the oracle here writes them out textbook-style on Python
floats (docs/model.md section 3, paper eqs (7)-(12)).

Tolerance: the oracle evaluates the same IEEE operations in the same order as the kernel, and
Python's math.sin/math.cos call the same C library as the kernel, so on this machine they agree
bit for bit (measured: max relative difference 0 over every comparison below). The tests allow
1e-12 relative (plus 1e-14 absolute for values near zero) because C and Python may round sin and
cos through different libm entry points on another platform (a few ulps per call); over these
runs of at most 10 RK4 steps from random states, a few-ulp difference in a stage grows by far
less than 1e3 (the fastest mode is 9.86 1/s, h <= 3.3 ms), so 1e-12 leaves a margin of 10 and
still fails on any change of the equations (a wrong sign or term changes the result at 1e-4
or more).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from foilsim import plant as plant_mod
from foilsim.kernel import KERNEL
from foilsim.plant import (
    NOMINAL,
    PlantDiverged,
    PlantLimits,
    PlantModel,
    _flap_accelerations,
    _nominal_terms,
    perturbed_coefficients,
)

ROOT = Path(__file__).resolve().parents[2]
RTOL, ATOL = 1e-12, 1e-14


def bits(values) -> bytes:
    return np.asarray(values, dtype="<f8").tobytes()


# -- the oracle: plain Python, the equations as written in docs/model.md section 3 -------------


def oracle_rhs(c, x, d_f, d_a, dz, dm):
    """x_dot = [z_dot, theta_dot, w_dot, q_dot] of eqs (7)-(9)."""
    z, theta, w, q = x
    rz = -c.a1 * w - c.a2 * z - c.a4 * q - c.a5 * theta - c.a6 * d_f - c.a7 * d_a + dz
    rm = -c.b2 * w - c.b3 * z - c.b4 * q - c.b5 * theta - c.b6 * d_f - c.b7 * d_a + dm
    det = 1.0 - c.a3 * c.b1
    return [w * math.cos(theta) - c.speed * math.sin(theta), q,
            (rz - c.a3 * rm) / det, (rm - c.b1 * rz) / det]


def oracle_inside(lim, x) -> bool:
    z, theta, w, q = x
    return (all(math.isfinite(v) for v in x) and z >= -lim.foil_depth
            and abs(z) <= lim.max_heave and abs(theta) <= lim.max_pitch)


def oracle_advance(c, lim, h, x, u, n_sub, dz, dm, m):
    """Textbook RK4, forcing at half-step index m + j; (state, steps done, inside)."""
    def plus(x, s, k):
        return [a + s * b for a, b in zip(x, k, strict=True)]

    for i in range(n_sub):
        j = m + 2 * i
        k1 = oracle_rhs(c, x, *u, dz[j], dm[j])
        k2 = oracle_rhs(c, plus(x, 0.5 * h, k1), *u, dz[j + 1], dm[j + 1])
        k3 = oracle_rhs(c, plus(x, 0.5 * h, k2), *u, dz[j + 1], dm[j + 1])
        k4 = oracle_rhs(c, plus(x, h, k3), *u, dz[j + 2], dm[j + 2])
        new = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
               for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]
        if not oracle_inside(lim, new):
            return x, i, False
        x = new
    return x, n_sub, True


def oracle_nominal(n, z, theta, z_dot, q):
    """(f0, f1, B00, B01, B10, B11) of eqs 10-12 (nominal_model's Notes)."""
    # B: the body accelerations per rad of each flap (the eqs at rest, no waves)
    bf = list(zip(oracle_rhs(n, [0.0] * 4, 1.0, 0.0, 0.0, 0.0)[2:],
                  oracle_rhs(n, [0.0] * 4, 0.0, 1.0, 0.0, 0.0)[2:], strict=True))
    w = (z_dot + n.speed * math.sin(theta)) / math.cos(theta)
    _, _, wd0, qd0 = oracle_rhs(n, [z, theta, w, q], 0.0, 0.0, 0.0, 0.0)
    c, s = math.cos(theta), math.sin(theta)
    return (wd0 * c - q * (w * s + n.speed * c), qd0, bf[0][0] * c, bf[0][1] * c,
            bf[1][0], bf[1][1])


def oracle_outputs(c, n, x, u, dz, dm):
    """(z_dot, dist_z, dist_theta): true x2_dot - f_bar - B u."""
    z, theta, w, q = x
    _, _, w_dot, q_dot = oracle_rhs(c, x, *u, dz, dm)
    z_dot = w * math.cos(theta) - c.speed * math.sin(theta)
    z_ddot = w_dot * math.cos(theta) - q * (w * math.sin(theta) + c.speed * math.cos(theta))
    f0, f1, b00, b01, b10, b11 = oracle_nominal(n, z, theta, z_dot, q)
    return z_dot, z_ddot - f0 - (b00 * u[0] + b01 * u[1]), q_dot - f1 - (b10 * u[0] + b11 * u[1])


def close(a, b, what):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=RTOL, atol=ATOL,
                               err_msg=what)


# -- random cases ------------------------------------------------------------------------------


class TableForcing:
    """A random forcing on the half-step grid: value m of a fixed random table (a pure function
    of the grid index, as the plant requires), in GridForcing form."""

    def __init__(self, rng, scale_z=5.0, scale_m=2.0, size=20000):
        self.dz = rng.normal(0.0, scale_z, size)
        self.dm = rng.normal(0.0, scale_m, size)

    def __call__(self, t0, dt, start, count):
        return self.dz[start:start + count], self.dm[start:start + count]


def _random_state(rng):
    return [float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-0.4, 0.4)),
            float(rng.uniform(-4.0, 4.0)), float(rng.uniform(-2.0, 2.0))]


def test_kernel_matches_the_oracle_on_random_calls():
    """2000 random calls (states, flaps, n_sub, coefficients, forcing, step): the state, the
    step count, the error and the outputs agree with the oracle."""
    rng = np.random.default_rng(20261216)
    diverged = 0
    zeros = np.zeros(20000)
    for case in range(200):
        coeffs = perturbed_coefficients(NOMINAL, 0.3, case)
        nominal = NOMINAL if case % 2 else perturbed_coefficients(NOMINAL, 0.2, case + 1000)
        forcing = TableForcing(rng) if rng.random() < 0.8 else None
        h = float(rng.choice([1e-3, 5e-4, 2e-3, 1.0 / 3.0 * 1e-2]))
        p = PlantModel(coeffs=coeffs, forcing_grid=forcing, internal_step=h, nominal=nominal,
                       start_time=float(rng.uniform(0.0, 10.0)))
        fz, fm = (zeros, zeros) if forcing is None else (forcing.dz, forcing.dm)
        x, k = _random_state(rng), int(rng.integers(0, 5000))
        p.set_state({"x": x, "k": k})
        for _ in range(10):
            u = (float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.8, 0.8)))
            n_sub = int(rng.integers(0, 11))
            want, done, inside = oracle_advance(coeffs, p.limits, h, x, u, n_sub, fz, fm, 2 * k)
            if inside:
                p.advance(u, n_sub)
            else:
                with pytest.raises(PlantDiverged):
                    p.advance(u, n_sub)
            close(p.x, want, f"case {case}")
            assert p.k == k + done and type(p.x) is list and all(type(v) is float for v in p.x)
            x, k = want, k + done
            if not inside:
                diverged += 1
                break
            out = p.output_values(u)
            close((out[2], out[5], out[6]),
                  oracle_outputs(coeffs, nominal, x, u, fz[2 * k], fm[2 * k]), f"case {case}")
            close(_nominal_terms(nominal, _flap_accelerations(nominal), x[0], x[1], x[2], x[3]),
                  oracle_nominal(nominal, x[0], x[1], x[2], x[3]), f"case {case}")
    assert diverged > 10  # the random flaps drive some runs out of the envelope: compared too


def test_outputs_with_array_flaps_and_large_values():
    """output_values with flaps as a float64 array, and at states where products are large."""
    rng = np.random.default_rng(7)
    p = PlantModel()
    for _ in range(500):
        x = [float(v) for v in rng.normal(0.0, 1.0, 4) * 10.0 ** rng.uniform(-8, 8, 4)]
        x[1] = float(rng.uniform(-1.5, 1.5))
        u = rng.normal(0.0, 1.0, 2) * 10.0 ** rng.uniform(-6, 3)
        p.set_state({"x": x, "k": 0})
        out = p.output_values(u)
        want = oracle_outputs(NOMINAL, NOMINAL, x, [float(v) for v in u], 0.0, 0.0)
        # the lumped disturbance of the nominal plant is a difference of large equal terms:
        # compared against their size (1e-12 of the largest term)
        scale = 1.0 + max(abs(v) for v in x) * 1e3 + float(np.max(np.abs(u))) * 1e2
        assert out[2] == pytest.approx(want[0], rel=RTOL, abs=ATOL)
        assert abs(out[5] - want[1]) <= RTOL * scale and abs(out[6] - want[2]) <= RTOL * scale


@pytest.mark.parametrize("x, match", [
    ([0.0, 0.0, 0.0, 1e300], None),  # huge terms in every stage
    ([-2.49, 0.0, -200.0, 0.0], "foils left the water"),  # in the first sub-step
    ([0.0, 0.52, 0.0, 5.0], "pitch"),  # pitch beyond 30 deg (0.524 rad)
    ([9.99, 0.0, 50.0, 0.0], "heave"),
])
def test_divergence_error_and_step_as_the_oracle(x, match):
    p = PlantModel()
    p.set_state({"x": x, "k": 7})
    want, done, inside = oracle_advance(NOMINAL, p.limits, p.h, x, (0.1, -0.1), 5,
                                        np.zeros(40), np.zeros(40), 14)
    assert not inside
    with pytest.raises(PlantDiverged, match=match):
        p.advance((0.1, -0.1), 5)
    assert p.k == 7 + done
    close(p.x, want, "last valid state")


def test_non_finite_states_are_refused():
    p = PlantModel()
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="set_state: x = .*allowed: 4 finite values"):
            p.set_state({"x": [0.0, bad, 0.0, 0.0], "k": 0})
    with pytest.raises(ValueError, match="theta = inf rad; allowed: finite"):
        _nominal_terms(NOMINAL, _flap_accelerations(NOMINAL), 0.0, math.inf, 0.0, 0.0)
    with pytest.raises(ValueError, match="n_sub = -1"):
        p.advance((0.0, 0.0), -1)


def test_numpy_arguments_give_the_same_bits():
    p, q = PlantModel(x0=(0.1, 0.0, 0.0, 0.0)), PlantModel(x0=(0.1, 0.0, 0.0, 0.0))
    p.advance(np.array([0.1, 0.0]), np.int64(5))
    q.advance((0.1, 0.0), 5)
    assert bits(p.x) == bits(q.x) and p.k == q.k


def test_calm_water_and_other_limits():
    lim = PlantLimits(foil_depth=1.0, max_pitch=0.2, max_heave=3.0)
    p = PlantModel(limits=lim, x0=(0.2, 0.05, 0.0, 0.0), internal_step=2.5e-4)
    x, k, zeros = list(p.x), 0, np.zeros(60)
    for step in range(300):  # open loop: the unstable heave mode leaves the envelope
        u = (0.02 * math.sin(0.1 * step), -0.01)
        x, done, inside = oracle_advance(NOMINAL, lim, p.h, x, u, 20, zeros, zeros, 0)
        k += done
        try:
            p.advance(u, 20)
            assert inside
        except PlantDiverged:
            assert not inside
        close(p.x, x, f"step {step}")
        assert p.k == k
        if not inside:
            break
    assert not inside and k > 1000


def test_textbook_rk4_in_waves():
    """40 steps in the irregular sea, forcing from WaveField.disturbance (any time)."""
    from foilsim.waves import SeaState, WaveField

    waves = WaveField(SeaState(seed=3), NOMINAL)
    coeffs = perturbed_coefficients(NOMINAL, 0.1, seed=3)
    p = PlantModel(coeffs=coeffs, forcing=waves.disturbance, x0=(0.01, 0.002, 0.1, -0.01))
    dz, dm = waves.disturbance(np.arange(81) * (0.5 * p.h))
    want, _, _ = oracle_advance(coeffs, p.limits, p.h, list(p.x), (0.02, -0.01), 40, dz, dm, 0)
    p.advance((0.02, -0.01), 40)
    close(p.x, want, "40 steps")


# -- determinism, layout, build ----------------------------------------------------------------


@pytest.mark.parametrize("controller", ["tsmc", "afontsmc"])
def test_closed_loop_is_deterministic_on_one_machine(controller):
    """2 s of the closed loop in waves, twice in one process: identical bytes."""
    from foilsim.closed_loop import RESULT_KEYS, LoopOptions, run_closed_loop

    opt = LoopOptions(controller=controller, stop_time=2.0, significant_wave_height=2.0, seed=3)
    a, b = run_closed_loop(opt), run_closed_loop(opt)
    for key in RESULT_KEYS:
        if key in a:
            assert bits(a[key]) == bits(b[key]), key


def test_parameter_layout_is_checked_by_name(monkeypatch):
    assert list(KERNEL.COEFFICIENTS) == [f for f in NOMINAL.__dataclass_fields__]
    assert set(KERNEL.SETTINGS) == {"step", "foil_depth", "max_pitch", "max_heave"}
    plant_mod._check_kernel_layout()
    wrong = SimpleNamespace(COEFFICIENTS=KERNEL.COEFFICIENTS[:-1], SETTINGS=KERNEL.SETTINGS)
    monkeypatch.setattr(plant_mod, "KERNEL", wrong)
    with pytest.raises(ImportError, match="COEFFICIENTS"):
        plant_mod._check_kernel_layout()


_BLOCKED = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "foilsim._kernel":
            raise ImportError("blocked by the test")
sys.meta_path.insert(0, Block())
from foilsim import plant
"""


def test_missing_kernel_is_a_clear_import_error():
    env = {**os.environ, "PYTHONPATH": f"{ROOT / 'components'}:{ROOT / 'harness'}"}
    proc = subprocess.run([sys.executable, "-c", _BLOCKED], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode != 0
    assert "ImportError: foilsim: the compiled kernel foilsim._kernel" in proc.stderr
    assert "make venv" in proc.stderr and "python -m foilcosim.nativebuild" in proc.stderr


def test_kernel_of_another_source_is_refused(tmp_path):
    package = tmp_path / "foilsim"
    shutil.copytree(ROOT / "components" / "foilsim", package,
                    ignore=shutil.ignore_patterns("__pycache__"))
    with open(package / "_kernel.c", "a") as f:
        f.write("/* edited after the build */\n")
    proc = subprocess.run([sys.executable, "-c", "import foilsim.plant"], capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(tmp_path)},
                          timeout=120)
    assert proc.returncode != 0
    assert "was built from another version of" in proc.stderr and "make venv" in proc.stderr
