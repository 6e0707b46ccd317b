"""The ``campaign`` command: a sweep spec (TOML) on a local pool or a Dask cluster
(:mod:`foilcosim.campaigns`)."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import (
    DEFAULT_OUT,
    UsageError,
    check_controllers,
    common_fmu,
    ensure_fmus,
    integer,
)


def add_parser(sub, fmt) -> None:
    """The ``campaign`` subparser."""
    p = sub.add_parser(
        "campaign", help="run a sweep spec (TOML) on a local pool or a Dask cluster",
        formatter_class=fmt,
        epilog="examples:\n  foilcosim campaign examples/campaign_quick.toml\n"
               "  foilcosim campaign spec.toml --scheduler tcp://HOST:8786 --out res\n"
               "  foilcosim campaign spec.toml --out res --resume\n")
    p.add_argument("spec", type=Path, help="campaign spec (TOML; see examples/)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786); default: the local pool")
    p.add_argument("--workers", type=integer("--workers", 1, 1024), default=2,
                   help="local worker processes (default 2; unused with --scheduler)")
    p.add_argument("--out", type=Path, default=None,
                   help="results folder (default: results/campaigns/<campaign name>)")
    p.add_argument("--resume", action="store_true",
                   help="run only the cases missing from OUT/cases.parquet")
    common_fmu(p)


def cmd_campaign(args) -> int:
    from foilcosim.campaigns import CampaignError, SpecError, load_spec, run_campaign
    from foilcosim.campaigns.table import SUMMARY_FILE

    try:
        spec = load_spec(args.spec)
    except SpecError as e:
        raise UsageError(str(e)) from None
    out = args.out or DEFAULT_OUT / "campaigns" / spec.name
    if not args.no_build:
        ensure_fmus(args.fmu_dir)
    check_controllers([c.case.controller for c in spec.cases], args.fmu_dir)
    try:
        run = run_campaign(spec, out, args.fmu_dir, args.workers, args.scheduler, args.resume,
                           progress=sys.stderr)
    except CampaignError as e:
        raise UsageError(str(e)) from None
    print(f"campaign {spec.name}: {len(run.rows)} cases ({run.n_run} run, {run.n_reused} "
          f"reused; {run.n_lost} lost control, {run.n_failed} failed) in {run.wall_time:.1f} s "
          f"on {run.engine}; tables in {out} ({SUMMARY_FILE} for the seed summary)")
    return 1 if run.n_failed else 0
