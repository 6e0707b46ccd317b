"""The plant in waves gives the same bits whatever CPU features numpy and OpenBLAS use.

Every per-step value is our own arithmetic (the C kernel foilsim._kernel with -ffp-contract=off,
math.* per element, numpy elementwise + - * / sqrt), so selecting other OpenBLAS kernels
(OPENBLAS_CORETYPE) or switching numpy's SIMD dispatch off (NPY_DISABLE_CPU_FEATURES) must not
change a bit. Only the C library's sin/cos/exp could differ between machines, and these
subprocesses share it. A short trajectory (craft_in_sea, Hs 2 m, 1 s of advance with constant
flaps, 200 macro steps of 5 RK4 steps) with its outputs, and the wave field's setup and sums,
are hashed in subprocesses under each setting and compared with the default run.
"""

from __future__ import annotations

import pytest
from cpu_kernels import other_environments, run_under

_PROBE = """
import hashlib
import numpy as np
from foilsim.plant import craft_in_sea
from foilsim.waves import SeaState, WaveField

digest = hashlib.sha256()
def add(values):
    digest.update(np.asarray(values, dtype="<f8").tobytes())

sea = SeaState(significant_wave_height=2.0, seed=5)
plant = craft_in_sea(sea, perturbation=0.1, z0=0.05, theta0=0.01)
u = (0.02, -0.01)
for _ in range(200):
    plant.advance(u, 5)
    add(plant.x)
    add(plant.output_values(u))
wf = WaveField(sea)
t = np.arange(401) * 2.5e-3
for arr in (wf.amplitude, wf.wave_number, wf._vel_amp, wf.elevation(t),
            wf.orbital_velocity(t, sea.x_fore), *wf.disturbance(t),
            *wf.disturbance_grid(0.0, 5e-4, 0, 801), wf.disturbance_rms(), [wf.m0]):
    add(arr)
print(digest.hexdigest())
"""


@pytest.fixture(scope="module")
def default_digest() -> str:
    return run_under(_PROBE, {})


@pytest.mark.parametrize("label", other_environments())
def test_same_sha256_under_other_cpu_dispatch(default_digest, label):
    assert run_under(_PROBE, other_environments()[label]) == default_digest, label


def test_same_sha256_twice(default_digest):
    assert run_under(_PROBE, {}) == default_digest
