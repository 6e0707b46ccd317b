"""The report's campaign section: the ablation ladder and the robustness map, with the
StateEstimator and unfiltered.

Reads ``<out>/campaigns/<name>/summary.md`` (written with the figures by ``foilcosim campaign``,
:mod:`foilcosim.campaigns.digest`) for the campaigns of :data:`CAMPAIGNS`, demotes its headings
under the report's and re-roots its figure links at the report (``campaigns/<name>/x.png``).
A campaign that was not run gets the command that produces it; a table without a summary (a
campaign of an older version) gets the ``--resume`` command that writes one without running any
case.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["CAMPAIGNS", "campaigns_section"]

CAMPAIGNS = (  # (folder under <out>/campaigns, its spec, title naming the loop, what it shows)
    ("ablation", "examples/campaign_ablation.toml",
     "Ablation ladder: paper (exact states), physical (sensor + StateEstimator) and "
     "physical-unfiltered (raw sensor samples)",
     "AFONTSMC with each of its additions removed, one at a time, in each loop"),
    ("robustness", "examples/campaign_robustness.toml",
     "Robustness map with the StateEstimator matched to the sensor",
     "the three controllers over sensor noise x measurement delay x servo rate limit, the "
     "estimator told the sensor's noise and delay at every point"),
    ("robustness-unfiltered", "examples/campaign_robustness_unfiltered.toml",
     "Robustness map, unfiltered (raw sensor samples, no estimator)",
     "the same map with raw sensor samples to the observer and the controllers"),
)
_LINK = re.compile(r"!\[([^\]]*)\]\(([^)/]+\.png)\)")


def _embed(text: str, folder: str) -> str:
    """summary.md under the report: '# Campaign' line dropped, '## X' -> '#### X', links
    re-rooted at `folder`."""
    lines = text.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    lines = [("##" + ln) if ln.startswith("## ") else ln for ln in lines]
    return _LINK.sub(lambda m: f"![{m.group(1)}]({folder}/{m.group(2)})",
                     "\n".join(lines)).strip()


def campaigns_section(out: Path) -> str:
    """Markdown of the campaign section for the results root `out`: per campaign its title
    (naming its loop), then its summary (which opens with the spec's description) or, when it
    was not run, what it shows and the command that produces it."""
    parts = []
    for name, spec, title, what in CAMPAIGNS:
        folder = Path(out) / "campaigns" / name
        parts += [f"### {title}", ""]
        summary = folder / "summary.md"
        if summary.is_file():
            parts += [f"`foilcosim campaign {spec}`, results in `campaigns/{name}/`.", "",
                      _embed(summary.read_text(encoding="utf-8"), f"campaigns/{name}"), ""]
            continue
        parts += [f"Campaign '{name}': {what}.", ""]
        if (folder / "cases.parquet").is_file():
            parts += [f"`campaigns/{name}/cases.parquet` exists but has no summary: "
                      f"`foilcosim campaign {spec} --resume` (add `--out` when the results "
                      "root is not `results/`) writes it and the figures without running the "
                      "finished cases.", ""]
        else:
            parts += [f"Not run. `make campaigns` runs every campaign and rewrites this "
                      f"report; or `foilcosim campaign {spec}` (local pool; `--scheduler "
                      "ADDRESS` for a Dask cluster), then `foilcosim report`.", ""]
    return "\n".join(parts).rstrip()
