"""Where the FMI tax goes: the closed loop through the FMUs, split per layer and component.

The FMUs' Python code runs in this interpreter (our native layer uses the running one), so the
slave methods can be timed from here. The master's round runs in C (foilcosim.master.fmiround:
one ctypes call per macro step for every fmi2SetReal/fmi2DoStep/fmi2GetReal); that call is
wrapped, and so are the shared base's ``do_step``/``get_real``/``set_real`` (called by the
native layer only where it cannot read or write the slave's values itself: live outputs) and
each component's ``advance`` (the core step and publishing its outputs). Per macro step and
component, in us:

    base     - the slave's do_step/get_real/set_real minus ``advance`` (fmu_base: guards, the
               fixed-step check, live-output getters)
    advance  - the component's ``advance`` (core model + publishing outputs)

and for all components together:

    bridge   - inside the C round but outside the slaves' Python methods: the C round, our
               native layer (value access through the slave's dict, the do_step call), the
               timers' own calls
    master   - the master's own Python (stepping loop, recording): total - C round

The timers add their own overhead (about 0.5 us per wrapped call), so the parts add up to more
than the plain loop; the plain loop is timed first, without wrappers. CPU time of the process
(``time.process_time``), fastest of ``--repeat``.

    .venv/bin/python bench/fmi_breakdown.py [--controller tsmc] [--stop 5] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from foilcosim.fmubuild import ROOT, build_all
from foilcosim.master import Master, MasterOptions, fmiround
from foilcosim.system import closed_loop

LAYERS = ("base", "advance")


def _run(system, fmus, stop: float, instrument: bool):
    """Seconds of the stepping loop and, if instrumented, seconds per (component, layer).

    The instrumented run wraps the slave classes BEFORE setup: the native layer binds each
    instance's methods when it instantiates it, so the FMUs' modules must already be loaded
    (a plain run first, :func:`main`)."""
    clock = time.process_time
    acc: dict = {}
    restore = []

    def wrap(owner, name, key_of):
        orig = getattr(owner, name)

        def timed(self, *args):
            start = clock()
            try:
                return orig(self, *args)
            finally:
                key = key_of(self)
                acc[key] = acc.get(key, 0.0) + clock() - start
        restore.append((owner, name, owner.__dict__.get(name)))
        setattr(owner, name, timed)

    if instrument:
        for base in _bases():
            for name in ("set_real", "get_real", "do_step"):
                wrap(base, name, lambda s: (s.instance_name, "py"))
            for cls in _leaves(base):
                wrap(cls, "advance", lambda s: (s.instance_name, "advance"))
        wrap(fmiround.Round, "run", lambda s: ("", "round"))
    master = Master(system, fmus, MasterOptions())
    try:
        master.setup()
        master.initialize()
        start = clock()
        master.run(stop)
        total = clock() - start
    finally:
        for owner, name, orig in reversed(restore):
            if orig is None:
                delattr(owner, name)
            else:
                setattr(owner, name, orig)
        master.terminate()
    return total, acc


def _leaves(base: type) -> list[type]:
    """The concrete slave classes under ``base`` (those without subclasses)."""
    out, todo = [], [base]
    while todo:
        subs = todo.pop().__subclasses__()
        out += [c for c in subs if not c.__subclasses__()]
        todo += [c for c in subs if c.__subclasses__()]
    return out


def _bases() -> tuple[type, ...]:
    """The shared base class of every loaded FMU: each FMU imports its own copy of
    ``fmu_base`` from its per-build package ``foilcosim_<model>_<h>`` (docs/model.md section 11)."""
    return tuple(m.FoilSlave for key, m in list(sys.modules.items())
                 if (key == "fmu_base" or key.endswith(".fmu_base")) and hasattr(m, "FoilSlave"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="tsmc")
    parser.add_argument("--stop", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    fmu_dir = ROOT / "fmus"
    build_all(fmu_dir)
    system = closed_loop(args.controller, fmu_dir)
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    steps = round(args.stop / 0.005)
    plain = min(_run(system, fmus, args.stop, False)[0] for _ in range(args.repeat))
    runs = [_run(system, fmus, args.stop, True) for _ in range(args.repeat)]
    total, acc = min(runs, key=lambda r: r[0])
    us = {k: v / steps * 1e6 for k, v in acc.items()}
    names = sorted({k[0] for k in us if k[0]})
    print(f"FMI loop ({args.controller}), {args.stop:g} s at 5 ms ({steps} macro steps), us per "
          f"macro step, fastest of {args.repeat}")
    print(f"plain loop {plain / steps * 1e6:.1f}; instrumented {total / steps * 1e6:.1f}")
    print(f"{'component':<18}" + "".join(f"{x:>9}" for x in LAYERS))
    sums = dict.fromkeys(LAYERS, 0.0)
    for n in names:
        py, adv = us.get((n, "py"), 0.0), us.get((n, "advance"), 0.0)
        row = {"base": py - adv, "advance": adv}
        for x in LAYERS:
            sums[x] += row[x]
        print(f"{n:<18}" + "".join(f"{row[x]:>9.1f}" for x in LAYERS))
    print(f"{'all':<18}" + "".join(f"{sums[x]:>9.1f}" for x in LAYERS))
    round_us = us.get(("", "round"), 0.0)
    py_all = sum(us.get((n, "py"), 0.0) for n in names)
    print(f"bridge (C round + native layer, all components): {round_us - py_all:.1f}")
    print(f"master (its own Python, instrumented run): {total / steps * 1e6 - round_us:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
