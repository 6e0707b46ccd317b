"""Plant facts through the built HydrofoilPlant FMU: eigenvalues, Hs recovered, disturbance RMS.

The FMU is held stable by the test suite's discrete LQR (tests/fmus/test_hydrofoil_plant.py) and
integrated at 10 ms for the long statistics runs (RK4 error ~1e-6, far below the statistics).
Run: .venv/bin/python bench/plant_facts.py   (about 40 s)
"""

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "fmus")]

from fmu_driver import Instance  # noqa: E402
from test_hydrofoil_plant import closed_loop  # noqa: E402

from foilsim.plant import NOMINAL, linearize  # noqa: E402

FMU = ROOT / "fmus" / "HydrofoilPlant.fmu"
FAST = {"internal_step": 0.01}


def run(parameters, n, names):
    inst = Instance(FMU, parameters={**FAST, **parameters})
    try:
        return closed_loop(inst, n, names)
    finally:
        inst.close()


def main():
    print("eigenvalues [1/s]:", np.sort(np.linalg.eigvals(linearize(NOMINAL)[0]).real))
    for seed in range(3):
        eta = run({"seed": seed}, 12000, ["wave_elevation"])[:, 0]
        print(f"seed {seed}: 4 std(elevation) over 1200 s = {4 * np.std(eta):.4f} m (Hs 1.5 m)")
    print("angle  dist_z RMS [m/s2]  dist_theta RMS [rad/s2]  (300 s, seeds 0-2 mean)")
    for angle in (30, 60, 90, 120, 150):
        rms = [
            np.sqrt(np.mean(d[200:] ** 2, axis=0))
            for d in (run({"encounter_angle": math.radians(angle), "seed": s}, 3000,
                          ["dist_z", "dist_theta"]) for s in range(3))
        ]
        rz, rm = np.mean(rms, axis=0)
        print(f"{angle:5d}  {rz:17.3f}  {rm:23.4f}")


if __name__ == "__main__":
    main()
