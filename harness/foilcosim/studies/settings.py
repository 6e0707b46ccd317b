"""Study settings (CLI options), study output and the run_info.json record."""

from __future__ import annotations

import json
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from foilcosim.fmubuild import ROOT
from foilcosim.studies.cases import CaseResult
from foilcosim.studies.parameters import (
    ANGLES_DEG,
    CONTROLLER_ORDER,
    DEFAULT_FMU_DIR,
    QUICK,
    STEP,
    STOP,
    WINDOW_START,
)
from foilcosim.studies.tables import Table


# ---------------------------------------------------------------------------------------------
@dataclass
class StudySettings:
    """Settings of a study run (CLI options).

    Parameters
    ----------
    seeds : tuple of int
        Plant seeds of every cell (mean and spread over them).
    stop : float or None
        Run length [s] (None: the study's default; for tracking: the time simulated after the
        step).
    step : float
        Macro step [s].
    window_start : float
        Metrics window start [s].
    jobs : int
        Worker processes.
    out : path
        Results root (each study writes ``out/<scenario>/<study>/``).
    scenario : {'paper', 'physical'}
        Servo and sensor parameter set of every run (:mod:`foilcosim.scenarios`).
    fmu_dir : path
    angles : tuple of float
        Encounter angles [deg] of the controller comparison.
    quick : bool
        Short horizons (tests): see :data:`QUICK`.
    progress : file or None
        Where to print per-case progress lines.
    controllers : tuple of str or None
        The controllers the comparison and the tracking study run (names and controller FMU
        paths, :mod:`foilcosim.controller_fmu`); None: :data:`CONTROLLER_ORDER` (and, in the
        comparison, the variants). :meth:`compared` gives the list.
    """

    seeds: tuple = (0, 1, 2, 3, 4)
    stop: float | None = None
    step: float = STEP
    window_start: float = WINDOW_START
    jobs: int = 2
    out: Path = ROOT / "results"
    scenario: str = "paper"
    fmu_dir: Path = DEFAULT_FMU_DIR
    angles: tuple = ANGLES_DEG
    quick: bool = False
    progress: Any = None
    controllers: tuple | None = None

    @classmethod
    def quick_settings(cls, out: Path, fmu_dir: Path = DEFAULT_FMU_DIR, jobs: int = 1,
                       **kw) -> StudySettings:
        """Short horizons, one seed, one angle (60 deg): what the tests run."""
        return cls(seeds=(0,), stop=QUICK["stop"], window_start=QUICK["window_start"],
                   jobs=jobs, out=Path(out), fmu_dir=Path(fmu_dir), angles=(60.0,), quick=True,
                   **kw)

    def study_dir(self, study: str) -> Path:
        """Where a study writes: ``out/<scenario>/<study>``."""
        return Path(self.out) / self.scenario / study

    def run_stop(self) -> float:
        return QUICK["stop"] if self.quick and self.stop is None else (self.stop or STOP)

    def compared(self) -> tuple[str, ...]:
        """The controllers of the comparison's and the tracking study's rows:
        ``controllers`` or :data:`CONTROLLER_ORDER`."""
        return tuple(self.controllers or CONTROLLER_ORDER)

    def run_window(self) -> float:
        stop = self.run_stop()
        return self.window_start if self.window_start < stop else 0.0


@dataclass
class StudyOutput:
    """What a study produced: its tables, files written, failures and wall time."""

    name: str
    tables: dict[str, Table]
    files: list[Path]
    failures: list[str]
    wall_time: float
    results: list[CaseResult] = field(default_factory=list, repr=False)

    def text(self) -> str:
        parts = [t.to_text() for t in self.tables.values()]
        if self.failures:
            parts.append("FAILED RUNS:\n" + "\n".join(f"  {f}" for f in self.failures))
        return "\n\n".join(parts)



def _finish(name: str, settings: StudySettings, results: list[CaseResult], tables: dict,
            files: list[Path], wall0: float, extra_info: Mapping[str, Any]) -> StudyOutput:
    out_dir = settings.study_dir(name)
    failures = [f"{r.case.describe()}: {r.error}" for r in results if r.status == "error"]
    lost = [f"{r.case.describe()}: {r.error}" for r in results if r.status == "lost_control"]
    wall = _time.perf_counter() - wall0
    info = {
        "study": name, "wall_time_s": round(wall, 2), "n_runs": len(results),
        "n_failed": len(failures), "failures": failures,
        "n_lost_control": len(lost), "lost_control": lost,
        "run_wall_times_s": [round(r.wall_time, 3) for r in results],
        "settings": {
            "seeds": list(settings.seeds), "step_s": settings.step,
            "window_start_s": settings.run_window(), "jobs": settings.jobs,
            "quick": settings.quick, "scenario": settings.scenario,
        },
        **extra_info,
    }
    info_path = out_dir / "run_info.json"
    info_path.parent.mkdir(parents=True, exist_ok=True)
    info_path.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    files.append(info_path)
    return StudyOutput(name, tables, files, failures, wall, results)

