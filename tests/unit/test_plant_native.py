"""The plant's C RK4 (foilsim._rk4, components/foilsim/_rk4.c) against its Python fallback, bit
for bit.

``PlantModel.advance`` integrates in the C kernel where it is built (``make fmus``, or
``foilcosim.nativebuild.build_plant_kernel``) and in Python otherwise (``plant.native = False``,
FOILSIM_NATIVE_PLANT=0, or no compiled module). The claim is bit-identity (the same IEEE
operations in the same order), so every comparison here is exact: the float64 bytes of the
states, of whole closed-loop runs, and the errors raised.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from foilsim import plant as plant_mod
from foilsim.closed_loop import RESULT_KEYS, LoopOptions, run_closed_loop
from foilsim.plant import (
    NOMINAL,
    PlantDiverged,
    PlantLimits,
    PlantModel,
    perturbed_coefficients,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def kernel():
    """The module foilsim._rk4, built here if needed; skip where it cannot be built."""
    if plant_mod.KERNEL is not None:
        return plant_mod.KERNEL
    if os.environ.get("FOILSIM_NATIVE_PLANT", "1").strip() == "0":
        pytest.skip("FOILSIM_NATIVE_PLANT=0: the plant kernel is switched off")
    from foilcosim.nativebuild import build_plant_kernel

    module, reason = build_plant_kernel()
    if module is None:
        pytest.skip(f"the plant kernel cannot be built here: {reason}")
    from foilsim import _rk4

    return _rk4


@pytest.fixture
def native(kernel, monkeypatch):
    """plant.KERNEL set to the C kernel for this test (whatever the import found)."""
    monkeypatch.setattr(plant_mod, "KERNEL", kernel)
    return kernel


def bits(values) -> bytes:
    return np.asarray(values, dtype="<f8").tobytes()


class TableForcing:
    """A random forcing on the half-step grid: value m of a fixed random table (a pure function
    of the grid index, as the plant requires), in GridForcing form."""

    def __init__(self, rng, scale_z=5.0, scale_m=2.0, size=20000):
        self.dz = rng.normal(0.0, scale_z, size)
        self.dm = rng.normal(0.0, scale_m, size)

    def __call__(self, t0, dt, start, count):
        return self.dz[start:start + count], self.dm[start:start + count]


def _pair(rng, seed):
    """Two plants with the same random coefficients, forcing, step and limits: C and Python."""
    coeffs = perturbed_coefficients(NOMINAL, 0.3, seed)
    nominal = NOMINAL if seed % 2 else perturbed_coefficients(NOMINAL, 0.2, seed + 1000)
    forcing = TableForcing(rng) if rng.random() < 0.8 else None
    h = float(rng.choice([1e-3, 5e-4, 2e-3, 1.0 / 3.0 * 1e-2]))
    t0 = float(rng.uniform(0.0, 10.0))
    made = []
    for native in (True, False):
        p = PlantModel(coeffs=coeffs, forcing_grid=forcing, internal_step=h, start_time=t0,
                       nominal=nominal)
        p.native = native
        made.append(p)
    return made


def _random_state(rng):
    return [float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-0.4, 0.4)),
            float(rng.uniform(-4.0, 4.0)), float(rng.uniform(-2.0, 2.0))]


def _advance(p, u, n_sub):
    try:
        p.advance(u, n_sub)
    except PlantDiverged as exc:
        return str(exc)
    return None


def test_kernel_is_used_where_built(native):
    assert PlantModel().native is True
    p = PlantModel()
    p.native = False
    assert p.native is False


def test_random_states_flaps_and_forcing_bit_for_bit(native):
    """2000 random calls (states, flaps, n_sub, coefficients, forcing, step): equal bits."""
    rng = np.random.default_rng(20261216)
    diverged = 0
    for case in range(200):
        c_plant, py_plant = _pair(rng, case)
        x = _random_state(rng)
        k = int(rng.integers(0, 5000))
        for p in (c_plant, py_plant):
            p.set_state({"x": x, "k": k})
        for _ in range(10):
            u = (float(rng.uniform(-0.8, 0.8)), float(rng.uniform(-0.8, 0.8)))
            n_sub = int(rng.integers(0, 11))
            err_c, err_py = _advance(c_plant, u, n_sub), _advance(py_plant, u, n_sub)
            assert err_c == err_py, case
            assert bits(c_plant.x) == bits(py_plant.x), case
            assert c_plant.get_state() == py_plant.get_state(), case
            assert type(c_plant.x) is list and all(type(v) is float for v in c_plant.x)
            if err_c is not None:
                diverged += 1
                break
            out_c = c_plant.output_values(u)
            memo_c = plant_mod._NOMINAL_MEMO[0]
            out_py = py_plant.output_values(u)
            memo_py = plant_mod._NOMINAL_MEMO[0]
            assert bits(out_c) == bits(out_py), case
            # the memo of _nominal_terms: same key objects (the returned ones), same values
            assert memo_c[2] is out_c[0] and memo_c[4] is out_c[2] and memo_c[5] is out_c[3]
            assert memo_c[0] is memo_py[0] and memo_c[1] is memo_py[1]
            assert bits(memo_c[2:6]) == bits(memo_py[2:6]), case
            assert bits(memo_c[6]) == bits(memo_py[6]), case
    assert diverged > 10  # the random flaps drive some runs out of the envelope: compared too


def test_outputs_with_array_flaps_and_large_values(native):
    """output_values with flaps as a float64 array, and at states where products are large."""
    rng = np.random.default_rng(7)
    c_plant, py_plant = PlantModel(), PlantModel()
    py_plant.native = False
    for _ in range(500):
        x = [float(v) for v in rng.normal(0.0, 1.0, 4) * 10.0 ** rng.uniform(-8, 8, 4)]
        x[1] = float(rng.uniform(-1.5, 1.5))
        u = rng.normal(0.0, 1.0, 2) * 10.0 ** rng.uniform(-6, 3)
        for p in (c_plant, py_plant):
            p.set_state({"x": x, "k": 0})
        assert bits(c_plant.output_values(u)) == bits(py_plant.output_values(u)), x


@pytest.mark.parametrize("x", [
    [0.0, 0.0, 0.0, 1e300],  # overflow to inf in a stage
    [0.0, 0.0, float("nan"), 0.0],  # NaN state (set_state does not check)
    [-2.49, 0.0, -200.0, 0.0],  # foils leave the water in the first sub-step
    [0.0, 0.6, 0.0, 0.0],  # pitch already beyond 30 deg (0.524 rad)
])
def test_divergence_raises_the_same_error_at_the_same_step(native, x):
    c_plant, py_plant = PlantModel(), PlantModel()
    py_plant.native = False
    errors = []
    for p in (c_plant, py_plant):
        p.set_state({"x": x, "k": 7})
        with pytest.raises(PlantDiverged) as info:
            p.advance((0.1, -0.1), 5)
        errors.append(str(info.value))
    assert errors[0] == errors[1]
    assert bits(c_plant.x) == bits(py_plant.x) and c_plant.k == py_plant.k


def test_infinite_pitch_raises_as_math_cos_does(native):
    """math.cos(inf) raises ValueError in Python; the kernel hands that case back to it."""
    for native_flag in (True, False):
        p = PlantModel()
        p.native = native_flag
        p.set_state({"x": [0.0, math.inf, 0.0, 0.0], "k": 0})
        with pytest.raises(ValueError, match="math domain error"):
            p.advance((0.0, 0.0), 1)


def test_state_is_the_same_object_kinds(native):
    """get/set state unchanged: a list of 4 floats and an int, round trip bit-exact."""
    p = PlantModel(x0=(0.1, 0.01, 0.2, -0.1))
    p.advance((0.05, 0.02), 5)
    state = p.get_state()
    q = PlantModel()
    q.set_state(state)
    p.advance((0.01, 0.0), 5)
    q.advance((0.01, 0.0), 5)
    assert bits(p.x) == bits(q.x) and p.k == q.k


def test_non_list_state_and_numpy_n_sub_take_the_python_path(native):
    p, q = PlantModel(x0=(0.1, 0.0, 0.0, 0.0)), PlantModel(x0=(0.1, 0.0, 0.0, 0.0))
    q.native = False
    p.x = tuple(p.x)  # not a list: Python path
    p.advance(np.array([0.1, 0.0]), np.int64(5))
    q.advance(np.array([0.1, 0.0]), 5)
    assert bits(p.x) == bits(q.x) and p.k == q.k


@pytest.mark.parametrize("controller", ["tsmc", "fotsmc", "afontsmc"])
def test_whole_closed_loop_runs_bit_for_bit(native, monkeypatch, controller):
    """2 s of the closed loop in waves (400 macro steps), C plant vs Python plant: every
    recorded signal has the same bytes."""
    opt = LoopOptions(controller=controller, stop_time=2.0, significant_wave_height=2.0, seed=3)
    with_c = run_closed_loop(opt)
    monkeypatch.setattr(plant_mod, "KERNEL", None)
    with_py = run_closed_loop(opt)
    for key in RESULT_KEYS:
        if key in with_c:
            assert bits(with_c[key]) == bits(with_py[key]), key


def test_calm_water_and_other_limits_bit_for_bit(native):
    lim = PlantLimits(foil_depth=1.0, max_pitch=0.2, max_heave=3.0)
    c_plant = PlantModel(limits=lim, x0=(0.2, 0.05, 0.0, 0.0), internal_step=2.5e-4)
    py_plant = PlantModel(limits=lim, x0=(0.2, 0.05, 0.0, 0.0), internal_step=2.5e-4)
    py_plant.native = False
    for step in range(300):  # open loop: the unstable heave mode leaves the envelope
        u = (0.02 * math.sin(0.1 * step), -0.01)
        err_c, err_py = _advance(c_plant, u, 20), _advance(py_plant, u, 20)
        assert err_c == err_py and bits(c_plant.x) == bits(py_plant.x), step
        if err_c is not None:
            break
    assert err_c is not None and c_plant.k == py_plant.k > 1000


_FALLBACK_PROBE = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "foilsim._rk4":
            raise ImportError("blocked by the test")
sys.meta_path.insert(0, Block())
from foilsim import plant
from foilsim.closed_loop import LoopOptions, run_closed_loop
assert plant.KERNEL is None and plant.PlantModel().native is False
r = run_closed_loop(LoopOptions(stop_time=0.1))
print("ok", len(r["time"]))
"""


def test_package_runs_without_the_compiled_kernel():
    env = {**os.environ, "PYTHONPATH": f"{ROOT / 'components'}:{ROOT / 'harness'}"}
    proc = subprocess.run([sys.executable, "-c", _FALLBACK_PROBE], capture_output=True,
                          text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("ok")


def test_switch_off_with_the_environment_variable():
    env = {**os.environ, "FOILSIM_NATIVE_PLANT": "0",
           "PYTHONPATH": f"{ROOT / 'components'}:{ROOT / 'harness'}"}
    proc = subprocess.run(
        [sys.executable, "-c", "from foilsim import plant; print(plant.KERNEL)"],
        capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "None"
