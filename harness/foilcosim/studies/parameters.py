"""Parameters of the studies, each declared once with its unit and source."""

from __future__ import annotations

import math

from foilcosim.fmubuild import ROOT

DEG = math.pi / 180.0
DEFAULT_FMU_DIR = ROOT / "fmus"
STUDIES = ("observer", "comparison", "tracking", "saturation", "sensitivity", "attribution",
           "perturbation")
SCENARIO_ORDER = ("paper", "physical", "physical-unfiltered", "physical-accel")  # as SCENARIOS
# `foilcosim compare` runs each study in these scenarios only (the wall-time budget of
# `make compare`, docs/decisions.md, "Four scenarios; which study runs in which"): the
# comparison and the perturbation study in every scenario, the other studies in 'paper' and in
# the autopilot loop 'physical'; every study runs in any scenario with --scenario.
COMPARE_SCENARIOS = {
    "observer": ("paper", "physical"),
    "tracking": ("paper", "physical"),
    "saturation": ("paper", "physical"),
    "sensitivity": ("paper",),
    "attribution": ("physical",),
}
# Seeds per cell of a study (every study command's default; --seeds N overrides it, --quick: 1).
# Enough for a 95 % interval of the seed mean of about +-10 % where the spread allows it, within
# the wall-time budget of `make compare`: the comparison (Tables 3-6, the claims) gets them, the
# other studies keep DEFAULT_SEEDS (the spreads measured by bench/seed_intervals.py and the
# budget: docs/decisions.md, "Statistics that decide"). 'physical-unfiltered' is chaotic: about
# 80-100 seeds would be needed there, which no budget allows, so it gets 5 and its wide
# intervals say so; 'physical-accel', a variant of the front end read beside 'physical', 5.
DEFAULT_SEEDS = 3
SCENARIO_SEEDS = {  # scenario -> {study: seeds per cell}; studies not named: DEFAULT_SEEDS
    "paper": {"comparison": 10},
    "physical": {"comparison": 10},
    "physical-unfiltered": {"comparison": 5},
    "physical-accel": {"comparison": 5},
}


def seeds_per_cell(scenario: str, study: str) -> int:
    """The number of seeds of `study`'s cells in `scenario` (:data:`SCENARIO_SEEDS`)."""
    return SCENARIO_SEEDS.get(scenario, {}).get(study, DEFAULT_SEEDS)


# --- parameters of the studies, each declared once -------------------------------------------
ANGLES_DEG = (30.0, 60.0, 90.0, 120.0, 150.0)  # encounter angles [deg], paper Tables 3-6
HS = 1.5  # significant wave height [m], paper Sec. 4.1
OBSERVER_ANGLE_DEG = 60.0  # [deg], paper Sec. 4.1
OBSERVER_GAINS = (  # g = diag(g_z, g_theta) [1/s], paper Table 2
    (2.0, 12.0), (5.0, 12.0), (10.0, 12.0), (15.0, 12.0), (18.0, 12.0),
    (10.0, 5.0), (10.0, 9.0), (10.0, 15.0),
)
IN_LOOP_GAIN = (10.0, 12.0)  # the observer in the loop, paper Sec. 4.1
DOB_NAME = "obs_dob"  # DOB (no fractional term) at g = IN_LOOP_GAIN, paper Figs 4-6
# The controllers every study runs: the paper's three and the LQR baseline (foilsim.lqr, a
# linear reference row the paper does not have; docs/decisions.md, "LQR baseline").
CONTROLLER_ORDER = ("tsmc", "fotsmc", "afontsmc", "lqr")
SLIDING_MODE = ("tsmc", "fotsmc", "afontsmc")  # the paper's controllers (its tables and claims)
REFERENCE_CONTROLLER = "lqr"  # the report compares each sliding-mode controller with it
CONTROLLER_LABELS = {"tsmc": "TSMC", "fotsmc": "FOTSMC", "afontsmc": "AFONTSMC", "lqr": "LQR"}
# Controller variants beyond the three defaults: name -> (controller kind,
# FMU parameter overrides, label). The three defaults are variants of themselves.
# 'fotsmc_nocomp' is the paper's "FOTSMC without saturation compensation" read literally: the
# FOTSMC FMU's variant 1, i.e. AFONTSMC with its anti-windup compensator removed and every other
# term kept (bit for bit AFONTSMC with antiwindup = false; docs/decisions.md).
VARIANTS = {
    "tsmc": ("tsmc", {}, "TSMC"),
    "tsmc_first_order": ("tsmc", {"controller.variant": 1}, "TSMC first-order sign law"),
    "fotsmc": ("fotsmc", {}, "FOTSMC"),
    "fotsmc_nocomp": ("fotsmc", {"controller.variant": 1}, "FOTSMC = AFONTSMC w/o compensator"),
    "afontsmc": ("afontsmc", {}, "AFONTSMC"),
    "lqr": ("lqr", {}, "LQR"),
}
VARIANT_ANGLE_DEG = 60.0  # the comparison runs the extra variants at this angle [deg]
COMPARISON_VARIANTS = ("tsmc_first_order", "fotsmc_nocomp")
# The comparison runs its variants in these scenarios (the budget of `make compare`: the
# controller definitions are compared in the paper's loop and in the autopilot loop).
VARIANT_SCENARIOS = ("paper", "physical")
SATURATION_VARIANTS = ("tsmc", "fotsmc", "fotsmc_nocomp", "afontsmc")
WINDOW_START = 10.0  # metrics over t >= 10 s [s]; docs/model.md section 8: 20 s, docs/decisions.md
STOP = 30.0  # run length [s]; docs/model.md section 8: 100 s; shorter: docs/decisions.md
STEP = 0.005  # macro step [s], docs/model.md section 8
TRACKING_STEP_TIMES = {"case1": 30.0, "case2": 50.0}  # t_s [s], paper Sec. 4.2
TRACKING_AMPLITUDE = 0.1  # half-height of the tanh step [m], paper Sec. 4.2
TRACKING_WIDTH = 0.1  # time scale of the tanh step [s], paper Sec. 4.2
TRACKING_AFTER = 15.0  # run length past the step [s]; docs/model.md sec. 8: 30 s; docs/decisions
TRACKING_LEAD = 5.0  # runs start this long before the step [s], docs/decisions.md
TRACKING_BAND_FRACTION = 0.05  # band = 5 % of the 0.2 m step = 0.01 m, docs/decisions.md
# Settling-time metrics: name -> band as a fraction of the 0.2 m step (the times are
# band-dependent, so both usual bands are reported; 'settle_time' is the 5 % one).
TRACKING_BANDS = {"settle_time": TRACKING_BAND_FRACTION, "settle_time_2pct": 0.02}
TRACKING_ANGLE_DEG = 60.0  # sea of the tracking runs in waves [deg], docs/decisions.md
# Tracking cells: case -> (condition, Hs [m], reference feed-forward), docs/decisions.md:
# case 1 in waves with the reference's derivatives fed forward (the system as wired) and
# without them (a set-point step), and the set-point step in calm water; case 2 (another wave
# realization) as a set-point step in waves.
TRACKING_CONDITIONS = {
    "case1": (("waves", HS, True), ("calm_setpoint", 0.0, False),
              ("waves_setpoint", HS, False)),
    "case2": (("waves_setpoint", HS, False),),
}
SATURATION_LIMIT_DEG = 5.0  # flap position limit [deg], docs/model.md section 4
SATURATION_RATE_DEG = 30.0  # flap rate limit [deg/s], docs/decisions.md
SATURATION_ANGLE_DEG = 60.0  # [deg]
# Saturation tasks: name -> (Hs [m], tanh step at case 1's t_s?), docs/decisions.md
# (a heavy-sea regulation scenario, e.g. "sea": (3.5, False), is supported but not run by
# default: at Hs 3-3.5 m a 5 deg flap loses control authority on some seeds).
# "regulation": the comparison's regulation task with the rate-limited servo, to show how the
# ordering changes once the flaps cannot follow TSMC's sampled sign law.
SATURATION_TASKS = {"step": (HS, True), "regulation": (HS, False)}
# Pitch-disturbance sensitivity (never a default): plant.moment_scale factors.
# 25 is about the ratio of the paper's moment-channel observer error to ours (Table 2:
# 0.159 vs 0.0064 rad/s^2 at g = (10, 12)), 5 its geometric midpoint to 1.
MOMENT_SCALES = (1.0, 5.0, 25.0)
SENSITIVITY_ANGLE_DEG = 60.0  # [deg], the observer study's angle (paper Sec. 4.1)
FEEDFORWARD = ("z_ref_dot", "z_ref_ddot", "theta_ref_dot", "theta_ref_ddot")
SERIES_INTERVAL = 0.05  # sample interval of the time-series CSVs [s] (keeps results small)
QUICK = {"stop": 5.0, "window_start": 1.0, "step_time": 2.0, "after": 3.0}  # --quick horizons

# Variables kept in a CaseResult's series (the representative runs); missing ones are skipped.
SERIES_VARIABLES = (
    "reference.z_ref", "reference.theta_ref", "plant.z", "plant.theta", "plant.wave_elevation",
    "plant.dist_z", "plant.dist_theta", "observer.dhat_z", "observer.dhat_theta",
    "actuator.flap_fore", "actuator.flap_aft", "controller.cmd_fore", "controller.cmd_aft",
    "actuator.saturated_fore", "actuator.saturated_aft",
)

