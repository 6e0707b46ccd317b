"""Campaigns: sweeps of closed-loop cases from a TOML spec, on a local pool or a Dask cluster.

:mod:`.spec` (TOML -> cases), :mod:`.run` (local pool or Dask, resume), :mod:`.table` (the tidy
cases table and the summary over seeds, Parquet + CSV). CLI: ``foilcosim campaign SPEC.toml``.
"""

from foilcosim.campaigns.run import CampaignError, CampaignInterrupted, CampaignRun, run_campaign
from foilcosim.campaigns.spec import CampaignSpec, SpecError, case_key, load_spec, parse_spec

__all__ = ["CampaignError", "CampaignInterrupted", "CampaignRun", "CampaignSpec", "SpecError",
           "case_key", "load_spec", "parse_spec", "run_campaign"]
