"""The ``deploy`` command: write the Python hint into FMUs (:mod:`foilcosim.deploy`)."""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(sub, fmt) -> None:
    p = sub.add_parser(
        "deploy", help="point FMUs at a Python (resources/foilcosim-python.txt)",
        formatter_class=fmt,
        epilog="examples:\n  foilcosim deploy fmus/*.fmu --python /opt/venv/bin/python3\n"
               "  foilcosim deploy fmus/HydrofoilPlant.fmu --remove\n")
    p.add_argument("fmus", type=Path, nargs="+", metavar="FMU", help="FMU archives to change")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--python", type=Path, metavar="PATH",
                       help="the python executable the FMUs start in a C host (checked first)")
    group.add_argument("--remove", action="store_true", help="remove the hint")


def cmd_deploy(args) -> int:
    from foilcosim.deploy import DeployError, deploy

    try:
        for fmu in args.fmus:
            print(deploy(fmu, None if args.remove else args.python))
    except (DeployError, OSError, KeyError) as exc:
        print(f"foilcosim deploy: {exc}", file=sys.stderr)
        return 2
    return 0
