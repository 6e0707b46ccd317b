"""Hot path of the closed loop: in-process vs FMI per macro step, per part, before vs after.

It first prints which compiled code each part of the loop runs here (:func:`kernels`: the core's
C kernel, the master's round, the FMUs' native layer, and numpy's SIMD dispatch and OpenBLAS's
CPU kernel, which no result depends on).

Per controller, in one run: the in-process loop (``foilsim.closed_loop.run_closed_loop``), the
same loop through the FMUs and our master (``foilcosim.master.Master.run`` with a memory
recorder, bit-identical results, tests/system/test_fmi_matches_in_process.py), their ratio (the
FMI tax), the master's per-run cost outside the stepping (``setup+end``: setup, initialize and
terminate, wall time in ms: extracting and instantiating the FMUs, removing the extracted files;
bench/fmi_overhead.py includes it in its per-step figure), and, with ``--parts``,
the in-process cost of each part of a macro step (plant advance and outputs, reference,
observer, controller, actuator; an instrumented copy of the loop, so the parts add up to a bit
more than the plain loop).

``--baseline DIR`` measures a second source tree too (a checkout of another commit, e.g. ``git
worktree add /tmp/base main``): the same measurements run with
``PYTHONPATH=DIR/components:DIR/harness`` (its FMUs are built into ``DIR/fmus``), alternating
round by round with this tree (every round of either tree in a fresh subprocess), and the table
shows both and their ratio. Times are CPU time of the process (``time.process_time``:
everything, FMUs included, runs in it), less sensitive than wall time to other processes on a
shared machine, still noisy: every figure is the fastest of ``--repeat`` rounds.

    .venv/bin/python bench/hot_path.py [--stop 5] [--repeat 3] [--parts] [--baseline DIR]
    .venv/bin/python bench/hot_path.py --forcing     # the wave forcing alone, per block size
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

KINDS = ("tsmc", "fotsmc", "afontsmc", "lqr")
PARTS = ("advance", "outputs", "reference", "observer", "controller", "actuator")


def _parts(kind: str, stop: float) -> dict:
    """us per macro step of each part of the in-process loop (instrumented copy; with the
    sensor of ``foilsim.closed_loop`` when the tree has one, counted under "reference"). A tree
    whose components have the Python-float forms (``plant.output_values``, ``step_values``, as
    ``run_closed_loop`` calls them) is timed through them, an older one through ``outputs`` /
    ``step``."""
    import numpy as np

    from foilsim.closed_loop import LoopOptions, _build

    opt = LoopOptions(controller=kind, stop_time=stop)
    built = _build(opt)
    if len(built) == 6:
        plant, sensor, observer, controller, servo, reference = built
    else:
        (plant, observer, controller, servo, reference), sensor = built, None
    if hasattr(plant, "output_values"):
        return _parts_values(opt, plant, sensor, observer, controller, servo, reference)
    n, h, n_sub = opt.n_steps, opt.step, opt.n_sub
    act = servo.evaluate(np.zeros(2))
    flap, excess = act.flap, act.excess
    plant.outputs(flap)
    acc = [0.0] * len(PARTS)
    clock = time.process_time
    for k in range(n):
        t0 = clock()
        plant.advance(flap, n_sub)
        t1 = clock()
        y = plant.outputs(flap)
        t2 = clock()
        ref, ref_dot, ref_ddot = reference.evaluate((k + 1) * h)
        x1, x2 = (y.z, y.theta), (y.z_dot, y.theta_dot)
        if sensor is not None:
            meas = sensor.step((x1[0], x1[1], x2[0], x2[1]))
            x1, x2 = meas[:2], meas[2:]
        t3 = clock()
        d_hat = observer.step(x1, x2, flap, ref, ref_dot, ref_ddot)
        t4 = clock()
        out = controller.step(x1, x2, ref, ref_dot, ref_ddot, d_hat, excess)
        t5 = clock()
        act = servo.step(out.cmd, h)
        flap, excess = act.flap, act.excess
        t6 = clock()
        for i, dt in enumerate((t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5)):
            acc[i] += dt
    return {p: a / n * 1e6 for p, a in zip(PARTS, acc, strict=True)}


def _parts_values(opt, plant, sensor, observer, controller, servo, reference) -> dict:
    """:func:`_parts` through the Python-float forms (the loop of ``run_closed_loop``)."""
    import numpy as np

    n, h, n_sub = opt.n_steps, opt.step, opt.n_sub
    act = servo.evaluate(np.zeros(2))
    flap, excess = tuple(act.flap.tolist()), tuple(act.excess.tolist())
    plant.output_values(flap)
    acc = [0.0] * len(PARTS)
    clock = time.process_time
    for k in range(1, n + 1):
        t0 = clock()
        plant.advance(flap, n_sub)
        t1 = clock()
        z, th, z_dot, q, _, _, _, _, _ = plant.output_values(flap)
        t2 = clock()
        ref, ref_dot, ref_ddot = reference.evaluate_values(k * h)
        meas = sensor.step((z, th, z_dot, q))
        x1, x2 = (meas[0], meas[1]), (meas[2], meas[3])
        t3 = clock()
        d_hat = observer.step_values(x1, x2, flap, ref, ref_dot, ref_ddot)
        t4 = clock()
        c0, c1, _, _, _ = controller.step_values(x1, x2, ref, ref_dot, ref_ddot, d_hat, excess)
        t5 = clock()
        f0, f1, e0, e1 = servo.step_values((c0, c1), h)
        flap, excess = (f0, f1), (e0, e1)
        t6 = clock()
        for i, dt in enumerate((t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5)):
            acc[i] += dt
    return {p: a / n * 1e6 for p, a in zip(PARTS, acc, strict=True)}


def forcing_costs(repeat: int) -> dict:
    """us per 5 ms macro step (10 half steps of 0.5 ms) of the wave forcing, per block size:
    ``WaveField.disturbance`` (one sine per component, foil and time) vs ``disturbance_grid``
    (phasor tables), CPU time, fastest of ``repeat``."""
    import numpy as np

    from foilsim.waves import SeaState, WaveField

    wf = WaveField(SeaState())
    out = {}
    for block in (11, 51, 201, 801):
        times = np.arange(block) * 5e-4
        runs = max(1, 4000 // block)
        best = {}
        for name, fn in (("direct", lambda: wf.disturbance(times)),  # noqa: B023
                         ("grid", lambda: wf.disturbance_grid(0.0, 5e-4, 0, block))):  # noqa: B023
            if not hasattr(wf, "disturbance_grid") and name == "grid":
                continue
            fastest = float("inf")
            for _ in range(repeat):
                start = time.process_time()
                for _ in range(runs):
                    fn()
                fastest = min(fastest, time.process_time() - start)
            best[name] = fastest / runs / (block - 1) * 10 * 1e6
        out[block] = best
    return out


def _openblas_core() -> str:
    """The kernel OpenBLAS picked for this CPU (numpy's bundled OpenBLAS), or why unknown."""
    import ctypes

    import numpy  # noqa: F401  (loads its OpenBLAS)

    with open("/proc/self/maps") as maps:
        paths = sorted({line.split()[-1] for line in maps if "openblas" in line.lower()})
    for path in paths:
        lib = ctypes.CDLL(path)
        for name in ("scipy_openblas_get_corename64_", "openblas_get_corename64_",
                     "openblas_get_corename"):
            get = getattr(lib, name, None)
            if get is not None:
                get.restype = ctypes.c_char_p
                return get().decode()
    return "unknown (no OpenBLAS loaded)"


def kernels() -> list[str]:
    """Which compiled code each part of the loop runs, in this process (lines to print)."""
    import numpy as np
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    from foilcosim.nativebuild import build_round_library, selected_layer
    from foilsim.kernel import KERNEL

    simd = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    library, reason = build_round_library()
    return [
        f"plant, waves: foilsim._kernel (C, -ffp-contract=off) {KERNEL.__file__}",
        "observer, controllers, actuator, GL operators: Python floats, numpy elementwise ops "
        "and numpy's pairwise sum",
        f"master round: C {library or reason}",
        f"FMU {selected_layer().describe()}",
        f"numpy {np.__version__}, SIMD dispatch {','.join(simd) or 'baseline'}; OpenBLAS "
        f"{_openblas_core()} (neither is on a path that changes results: "
        f"tests/unit/test_reproducible.py)",
    ]


def measure(stop: float, parts: bool) -> dict:
    """One round: {kind: {"core": us/step, "fmi": us/step, parts...}} for this source tree."""
    from foilcosim.fmubuild import ROOT, build_all
    from foilcosim.master import Master, MasterOptions
    from foilcosim.observers import MemoryRecorder
    from foilcosim.system import closed_loop
    from foilsim.closed_loop import LoopOptions, run_closed_loop

    fmu_dir = ROOT / "fmus"
    build_all(fmu_dir)
    steps = round(stop / 0.005)
    out = {}
    for kind in KINDS:
        system = closed_loop(kind, fmu_dir)
        fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
        options = LoopOptions(controller=kind, stop_time=stop)
        start = time.process_time()
        run_closed_loop(options)
        core = time.process_time() - start
        master = Master(system, fmus, MasterOptions())
        try:
            wall = time.perf_counter()
            master.setup()
            master.initialize()
            wall = time.perf_counter() - wall
            start = time.process_time()
            master.run(stop, [MemoryRecorder()])
            fmi = time.process_time() - start
        finally:
            end = time.perf_counter()
            master.terminate()
            wall += time.perf_counter() - end
        out[kind] = {"core": core / steps * 1e6, "fmi": fmi / steps * 1e6, "setup": wall * 1e3}
        if parts:
            out[kind].update(_parts(kind, stop))
    return out


def _round_in(tree: Path | None, stop: float, parts: bool) -> dict:
    """One round in a fresh interpreter (this tree for None): every tree starts alike, not
    behind the heap of the rounds before it."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join(
            [str(tree / "components"), str(tree / "harness"), env.get("PYTHONPATH", "")]
        )
    cmd = [sys.executable, __file__, "--worker", "--stop", str(stop)] + (["--parts"] * parts)
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _fastest(rounds: list[dict]) -> dict:
    return {k: {m: min(r[k][m] for r in rounds) for m in rounds[0][k]} for k in rounds[0]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=5.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3, help="rounds (fastest kept)")
    parser.add_argument("--parts", action="store_true", help="per-part in-process costs")
    parser.add_argument("--baseline", type=Path, help="source tree to compare against")
    parser.add_argument("--forcing", action="store_true",
                        help="only the wave forcing cost per block size (direct vs grid)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(measure(args.stop, args.parts)))
        return 0
    if args.forcing:
        print("wave forcing, us per 5 ms macro step (10 half steps), CPU time, fastest of "
              f"{args.repeat}")
        print(f"{'block':>6} {'direct':>8} {'grid':>8} {'ratio':>7}")
        for block, b in forcing_costs(args.repeat).items():
            grid = b.get("grid", float("nan"))
            print(f"{block:>6} {b['direct']:>8.1f} {grid:>8.1f} {b['direct'] / grid:>7.2f}")
        return 0
    print("kernels:\n" + "\n".join(f"  {line}" for line in kernels()))
    trees = {"now": None}
    if args.baseline is not None:
        trees = {"before": args.baseline.resolve(), "now": None}
    rounds: dict[str, list] = {name: [] for name in trees}
    for _ in range(args.repeat):
        for name, tree in trees.items():
            rounds[name].append(_round_in(tree, args.stop, args.parts))
    best = {name: _fastest(r) for name, r in rounds.items()}
    steps = round(args.stop / 0.005)
    print(f"closed loop, {args.stop:g} s at 5 ms ({steps} macro steps), us per macro step, "
          f"fastest of {args.repeat} rounds" + (" (before / now alternating)" if len(trees) > 1
                                                else ""))
    metrics = ["core", "fmi", "setup"] + (list(PARTS) if args.parts else [])
    head = f"{'controller':<10} {'quantity':<12}" + "".join(f"{n:>9}" for n in trees)
    print(head + ("  before/now" if len(trees) > 1 else ""))
    for kind in KINDS:
        for m in metrics + ["fmi/core"]:
            vals = []
            for name in trees:
                b = best[name][kind]
                vals.append(b["fmi"] / b["core"] if m == "fmi/core" else b[m])
            label = {"core": "in-process", "fmi": "FMI", "fmi/core": "FMI tax",
                     "setup": "setup+end ms"}.get(m, m)
            fmt = "{:>9.2f}" if m == "fmi/core" else "{:>9.1f}"
            line = f"{kind:<10} {label:<12}" + "".join(fmt.format(v) for v in vals)
            if len(vals) > 1 and m != "fmi/core":
                line += f"  {vals[0] / vals[1]:>9.2f}x"
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
