"""The paper's Section 4 studies run through the FMI master on the SSP closed-loop system.

A study is a list of :class:`Case` records (plain, picklable, JSON-describable); a run is a pure
function of its case, :func:`run_case`: build the system records (``foilcosim.system.closed_loop``
plus any extra observer components), run them with :func:`foilcosim.master.simulate`, compute the
metrics. :func:`run_cases` runs a campaign on a process pool (:mod:`foilcosim.pool`, one whole
case per task; a dead worker costs only its case, retried once); results come back in the order
of the cases, so they do not depend on the number of workers or on completion order, and a case
that fails is returned as a failed :class:`CaseResult` carrying its case and the error message
(nothing is lost). A run whose craft leaves the plant's envelope has status 'lost_control'.

Every study runs in one scenario (``StudySettings.scenario``: 'paper' or 'physical',
:mod:`foilcosim.scenarios`) and writes ``<out>/<scenario>/<study>/``. Studies (docs/model.md
section 8, paper Sec. 4; choices in docs/decisions.md):

1. ``observer`` (Table 2, Figs 3-6): ONE closed-loop run per seed, AFONTSMC with the in-loop
   FNDOB g = diag(10, 12); nine more DisturbanceObserver instances (the eight gains of Table 2
   and a DOB, i.e. lambda1 = 0 / ``fractional = false``, at g = (10, 12)) read the same
   measurement, reference and applied flaps and drive nothing. Metric: RMSE of the estimation
   error in the heave-force channel dist_z - dhat_z [m/s^2] and the pitch-moment channel
   dist_theta - dhat_theta [rad/s^2] (normalized units of docs/model.md section 3), eq (38).
2. ``comparison`` (Tables 3-6, Figs 7-14): TSMC, FOTSMC, AFONTSMC at chi = 30..150 deg, Hs 1.5 m,
   regulation, and the controller variants (first-order TSMC, AFONTSMC without compensator) at
   60 deg; heave RMSE and mean |e| [m], pitch RMSE and mean |e| [deg] per eq (38), flap RMS and
   RMS flap rate [deg, deg/s] (chattering), fraction of time saturated, fraction of time in the
   regularised zones.
3. ``tracking`` (Figs 15-16): z_ref = 0.1 tanh((t - t_s)/0.1), t_s = 30 s (case 1) and 50 s
   (case 2). Each run starts 5 s before the step with the craft at rest on the reference
   (z0 = -0.1 m) and ends 15 s after it. Conditions: 'waves' (Hs 1.5 m, 60 deg; case 1) as
   wired (the reference's derivatives fed forward to controller and observer), and
   '*_setpoint' (the same step without those derivative connections: a set-point step).
   Settling time = time from t_s until |z - z_ref| stays within the band to the end of the run
   (NaN if it never does), at 5 % (10 mm) and 2 % (4 mm) of the 0.2 m step; reaching time
   T_reach = 0 if the error never leaves the 5 % band during [t_s, t_s + 3 w] (w = 0.1 s),
   else the time from t_s to the first sample at or after t_s + 3 w inside the band.
4. ``saturation`` (beyond the paper, docs/model.md section 4): flap limit +-5 deg and a 30 deg/s
   rate limit, chi 60 deg, with the three controllers and AFONTSMC without its compensator;
   task 'step' = the case-1 tanh step in Hs 1.5 m (as wired), metrics from t_s; task
   'regulation' = the comparison's regulation task.
5. ``sensitivity`` (beyond the paper, never a default): the wave pitch moment scaled by
   ``plant.moment_scale`` in (1, 5, 25), the three controllers at 60 deg.
6. ``perturbation`` (beyond the paper, every scenario): the three controllers at 60 deg on the
   first 3 seeds with z0 = 1e-12 m and macro steps 2.5 / 10 ms against the base run: per-run
   relative changes, the chaos rule, the paired verdicts across the variants
   (:mod:`.perturbation`).

Metrics (eq 38) over the window t >= ``window_start`` (default 10 s; the tracking and step
cases: t >= t_s): E_RMSE = sqrt(mean(e^2)), E_avg = mean(|e|), e = x - x_ref; angles in deg. RMS
flap rate = RMS of the backward difference of the applied flap divided by h [deg/s]
(:mod:`foilsim.metrics`, the one definition the in-process loop uses too, on the recorded signals).
Default horizons (30 s runs, 10 s exclusion, tracking 5 s + 15 s) are shorter than docs/model.md
section 8's (100 s, 20 s, 30 s) so that ``foilcosim compare`` with the seeds of
:data:`~foilcosim.studies.parameters.SCENARIO_SEEDS` in every scenario fits its wall-time budget
on 2 cores; ``--stop``/``--window`` restore the longer ones (docs/decisions.md). Tables give per
cell the seed mean, its 95 % interval and n (:func:`~foilcosim.studies.tables.summarize`).
Signs: z DOWN, theta BOW UP, positive flap = more lift (docs/model.md section 2).

Every study writes CSV tables, one representative time-series CSV per cell (the first seed,
decimated) and PNG figures (matplotlib, Agg) under ``<out>/<study>/``, plus ``run_info.json``
(settings, failures, wall time: the only file that changes between identical runs).

Layout (one concept per module): :mod:`.parameters` (the studies' parameters, declared once),
:mod:`.cases` (Case, its SSP system, one simulation), :mod:`.ranges` (the case quantities),
:mod:`.case_metrics`, :mod:`.runner` (one case, a campaign), :mod:`.tables`, :mod:`.settings`,
:mod:`.figures`, and one module per study
(:mod:`.observer_study`, :mod:`.comparison`, :mod:`.tracking`, :mod:`.saturation`,
:mod:`.sensitivity`, :mod:`.attribution`, :mod:`.perturbation`), registered by name in
:mod:`.registry`.
"""

from foilcosim.studies.case_metrics import case_metrics, reaching_time, rms, settling_time
from foilcosim.studies.cases import Case, CaseResult, case_parameters, case_system, simulate_case
from foilcosim.studies.comparison import SUMMARY_METRICS, comparison_cases, comparison_study
from foilcosim.studies.observer_study import observer_cases, observer_study
from foilcosim.studies.parameters import (
    ANGLES_DEG,
    CONTROLLER_LABELS,
    CONTROLLER_ORDER,
    DEFAULT_FMU_DIR,
    FEEDFORWARD,
    OBSERVER_GAINS,
    QUICK,
    SCENARIO_ORDER,
    STEP,
    STOP,
    STUDIES,
    TRACKING_AMPLITUDE,
    TRACKING_BAND_FRACTION,
    TRACKING_BANDS,
    VARIANTS,
    WINDOW_START,
)
from foilcosim.studies.registry import CASE_BUILDERS, STUDY_FUNCTIONS
from foilcosim.studies.runner import run_case, run_cases
from foilcosim.studies.saturation import saturation_cases, saturation_study
from foilcosim.studies.sensitivity import sensitivity_cases, sensitivity_study
from foilcosim.studies.settings import StudyOutput, StudySettings
from foilcosim.studies.tables import Table, summarize
from foilcosim.studies.tracking import tracking_cases, tracking_study

__all__ = [
    "ANGLES_DEG",
    "FEEDFORWARD",
    "QUICK",
    "STEP",
    "STOP",
    "SUMMARY_METRICS",
    "WINDOW_START",
    "CONTROLLER_LABELS",
    "CONTROLLER_ORDER",
    "DEFAULT_FMU_DIR",
    "OBSERVER_GAINS",
    "STUDIES",
    "Case",
    "CaseResult",
    "StudyOutput",
    "StudySettings",
    "Table",
    "case_metrics",
    "case_system",
    "comparison_cases",
    "comparison_study",
    "observer_cases",
    "observer_study",
    "reaching_time",
    "rms",
    "run_case",
    "run_cases",
    "saturation_cases",
    "saturation_study",
    "settling_time",
    "simulate_case",
    "case_parameters",
    "CASE_BUILDERS",
    "STUDY_FUNCTIONS",
    "summarize",
    "tracking_cases",
    "tracking_study",
    "sensitivity_cases",
    "sensitivity_study",
    "SCENARIO_ORDER",
    "VARIANTS",
    "TRACKING_AMPLITUDE",
    "TRACKING_BAND_FRACTION",
    "TRACKING_BANDS",
]
