"""In-process closed loop (no FMI): reference, plant, sensor, estimator, observer, controller,
servo.

The same sequence and semantics as the FMI master in Gauss-Seidel order, on the core objects, so
it is the reference result for the co-simulation and the baseline of its overhead. Macro step h
(default 5 ms), plant internal RK4 step 1 ms (docs/model.md section 8), integer time t_k = t0 + k h.

Initialisation at t0, as in the FMUs (docs/decisions.md, sampling semantics): measurement y_0
from the plant state x0 and ref_0; the observer and the controller have not sampled yet, so
d_hat_0 = 0 and cmd_0 = 0 (their outputs' start values), flap_0 = actuator output for cmd_0,
excess_0 = flap_0 - cmd_0. The first samples of the observer and the controller are taken at t_1.
Macro step k = 0 .. N-1 (values at t_{k+1}):

    plant.advance(flap_k, n_sub)                       -> y_{k+1} (outputs with flap_k applied)
    ref_{k+1}   = reference(t_{k+1})
    m_{k+1}     = sensor.step(y_{k+1})                 (measured y; ideal sensor: m = y exactly)
    a_{k+1}     = sensor.step_acc_z(z_ddot_{k+1})      (measured z_ddot; 0 when the channel is off)
    x_{k+1}     = estimator.step(m_{k+1}, flap_k, a_{k+1})  (estimate; disabled: x = m exactly)
    d_hat_{k+1} = observer(x_{k+1}, flap_k, ref_{k+1})            (applied flaps of the step)
    cmd_{k+1}   = controller(x_{k+1}, ref_{k+1}, d_hat_{k+1}, excess_k)
    flap_{k+1}, excess_{k+1} = actuator.step(cmd_{k+1}, h)        (ideal: sat(cmd_{k+1}))

excess is the one the controller names (``excess_source``, AFONTSMC's ``AntiWindupGains.excess``):
the servo's applied - commanded, or the position saturation sat(cmd_{k+1}) - cmd_{k+1}.

The motion sensor (:mod:`foilsim.sensor`, the MotionSensor FMU) samples once per macro step, from
t_1 on, like the observer; its recorded outputs at t0 are 0 (the FMU's start values). The state
estimator (:mod:`foilsim.estimator`, the StateEstimator FMU, off by default) ticks with it, in
the same macro step (its tick 0 is the sensor's tick 0); its recorded outputs at t0 are 0 too.
Metrics are computed from the TRUE states (keys z, theta, ...), never from the measured or
estimated ones (z_meas, z_est, ...), except the estimation-error metrics (est_*_rmse).

The plant is built by :func:`foilsim.plant.craft_in_sea`, the construction the HydrofoilPlant
FMU uses too: true coefficients perturbed from one seed, waves from the same seed with the
nominal lever factors, x0 = [z0, theta0, U tan(theta0), 0] so that z_dot(0) = 0.

Metrics (:func:`metrics`): those of :mod:`foilsim.metrics` (the one definition shared with the
FMI runs: paper eq (38) on e = x - x_d, the RMS flap rate as the chattering measure, ...) over
t >= t_start; :func:`convergence_time` (re-exported from there): the time after the step centre
from which |y - y_final| <= band * |step height| holds to the end of the record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from foilsim.actuator import ActuatorParameters, FlapServo
from foilsim.controllers import (
    CONTROLLER_KINDS,
    AdaptiveGains,
    AntiWindupGains,
    ControllerGains,
    FotsmcGains,
    FractionalGains,
    LqrGains,
    TsmcGains,
    make_controller,
)
from foilsim.estimator import EstimatorParameters, StateEstimator
from foilsim.metrics import IN_PROCESS, TIME_TOL, MetricSettings, batch_metrics, convergence_time
from foilsim.observer import DisturbanceObserver, ObserverParameters
from foilsim.plant import NOMINAL, PlantDiverged, craft_in_sea
from foilsim.reference import HeightReference, ReferenceParameters
from foilsim.sensor import MotionSensor, SensorParameters
from foilsim.waves import SeaState

__all__ = [
    "LoopOptions", "RESULT_KEYS", "compare", "convergence_time", "metrics", "run_closed_loop",
]

RESULT_KEYS = (
    "time", "z", "theta", "z_dot", "theta_dot", "z_ref", "theta_ref", "dist_z", "dist_theta",
    "dhat_z", "dhat_theta", "cmd_fore", "cmd_aft", "flap_fore", "flap_aft", "s_z", "s_theta",
    "gain_hat", "wave_elevation", "z_meas", "theta_meas", "z_dot_meas", "theta_dot_meas",
    "acc_z_meas", "z_est", "theta_est", "z_dot_est", "theta_dot_est",
)


@dataclass(frozen=True)
class LoopOptions:
    """Options of one closed-loop run (each: unit, default, source).

    Attributes
    ----------
    controller : str
        'tsmc' | 'fotsmc' | 'afontsmc' | 'lqr' (the linear baseline). Default 'afontsmc'.
    significant_wave_height : float
        Hs [m]; 0 = calm water. Default 1.5 (paper Sec. 4.1).
    encounter_angle : float
        [rad], 0 following, pi/2 beam, pi head seas. Default 60 deg (paper Sec. 4.1).
    n_waves : int
        Wave components. Default 100 (docs/model.md section 4).
    seed : int
        Seed of the waves and of the coefficient perturbation (as the plant FMU). Default 0.
    perturbation : float
        Relative +- perturbation of every plant coefficient. Default 0.10 (paper Sec. 4.1).
    z0, theta0 : float
        Initial heave [m] and pitch [rad] (z_dot(0) = theta_dot(0) = 0). Default 0.
    flap_limit : float
        Position limit of both flaps [rad]. Default 45 deg (paper Sec. 4.1).
    rate_limit : float
        Flap slew-rate limit [rad/s], 0 = none. Default 0.
    time_constant : float
        Servo lag [s], 0 = ideal. Default 0.
    reference : ReferenceParameters
        Desired heave/pitch. Default regulation to 0.
    stop_time : float
        [s]. Default 100 (docs/model.md section 8).
    step : float
        Macro step h [s]. Default 5e-3 (docs/model.md section 8).
    internal_step : float
        Plant RK4 step [s], must divide h. Default 1e-3 (docs/model.md section 8).
    observer_fractional : bool
        FNDOB (True, default) or DOB (False).
    memory : str
        Fractional memory of observer and controllers, 'bounded' (default) or 'full'.
    moment_scale : float
        Sensitivity factor on the wave pitch moment dM only (``foilsim.waves.SeaState``),
        default 1; never a default of a study.
    common, tsmc, fractional, adaptive, antiwindup, fotsmc, lqr :
        Controller gain groups (``foilsim.controllers``), defaults there; the variants are
        ``tsmc.variant`` and ``fotsmc.variant``; ``lqr`` is the LQR baseline's only group.
    observer : ObserverParameters
        Observer parameters (its ``fractional`` and ``memory`` are overridden by the two fields
        above). Default paper values.
    sensor : SensorParameters
        Motion sensor between plant and observer/controller (``foilsim.sensor``). Default: ideal
        (exact states, the paper's setting).
    estimator : EstimatorParameters
        State estimator between the sensor and the observer/controller (``foilsim.estimator``).
        Default: off (exact pass-through of the measurements).
    """

    controller: str = "afontsmc"
    significant_wave_height: float = 1.5
    encounter_angle: float = math.radians(60.0)
    n_waves: int = 100
    seed: int = 0
    perturbation: float = 0.10
    z0: float = 0.0
    theta0: float = 0.0
    flap_limit: float = math.radians(45.0)
    rate_limit: float = 0.0
    time_constant: float = 0.0
    reference: ReferenceParameters = field(default_factory=ReferenceParameters)
    stop_time: float = 100.0
    step: float = 5e-3
    internal_step: float = 1e-3
    observer_fractional: bool = True
    memory: str = "bounded"
    common: ControllerGains = field(default_factory=ControllerGains)
    tsmc: TsmcGains = field(default_factory=TsmcGains)
    fractional: FractionalGains = field(default_factory=FractionalGains)
    adaptive: AdaptiveGains = field(default_factory=AdaptiveGains)
    antiwindup: AntiWindupGains = field(default_factory=AntiWindupGains)
    fotsmc: FotsmcGains = field(default_factory=FotsmcGains)
    lqr: LqrGains = field(default_factory=LqrGains)
    moment_scale: float = 1.0
    observer: ObserverParameters = field(default_factory=ObserverParameters)
    sensor: SensorParameters = field(default_factory=SensorParameters)
    estimator: EstimatorParameters = field(default_factory=EstimatorParameters)

    def __post_init__(self):
        if self.controller not in CONTROLLER_KINDS:
            raise ValueError(
                f"LoopOptions.controller = {self.controller!r}: allowed values are "
                f"{CONTROLLER_KINDS}"
            )
        for name in ("stop_time", "step", "internal_step"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"LoopOptions.{name} = {v!r} s: must be finite and > 0")
        n_sub = round(self.step / self.internal_step)
        if n_sub < 1 or abs(n_sub * self.internal_step - self.step) > 1e-9 * self.step:
            raise ValueError(
                f"LoopOptions.internal_step = {self.internal_step!r} s must divide step = "
                f"{self.step!r} s into an integer number (>= 1) of RK4 steps"
            )
        if not isinstance(self.reference, ReferenceParameters):
            raise ValueError(f"LoopOptions.reference = {self.reference!r}: ReferenceParameters")
        if not isinstance(self.sensor, SensorParameters):
            raise ValueError(f"LoopOptions.sensor = {self.sensor!r}: SensorParameters")
        if not isinstance(self.estimator, EstimatorParameters):
            raise ValueError(f"LoopOptions.estimator = {self.estimator!r}: EstimatorParameters")

    @property
    def n_steps(self) -> int:
        """Number of macro steps N = round(stop_time / step)."""
        return int(round(self.stop_time / self.step))

    @property
    def n_sub(self) -> int:
        """Plant RK4 steps per macro step."""
        return int(round(self.step / self.internal_step))


def _build(opt: LoopOptions):
    nominal = NOMINAL
    sea = SeaState(
        significant_wave_height=opt.significant_wave_height,
        encounter_angle=opt.encounter_angle,
        speed=nominal.speed,
        n_waves=opt.n_waves,
        seed=opt.seed,
        moment_scale=opt.moment_scale,
    )
    plant = craft_in_sea(sea, nominal, perturbation=opt.perturbation,
                         internal_step=opt.internal_step, z0=opt.z0, theta0=opt.theta0)
    obs_params = replace(opt.observer, fractional=opt.observer_fractional, memory=opt.memory)
    observer = DisturbanceObserver(obs_params, opt.step)
    controller = make_controller(
        opt.controller, opt.step, opt.memory, opt.common, opt.tsmc, opt.fractional,
        opt.adaptive, opt.antiwindup, nominal, opt.fotsmc, opt.lqr,
    )
    servo = FlapServo(
        ActuatorParameters(
            limit_fore=opt.flap_limit,
            limit_aft=opt.flap_limit,
            rate_limit=opt.rate_limit,
            time_constant=opt.time_constant,
        )
    )
    sensor = MotionSensor(opt.sensor, opt.step)
    estimator = StateEstimator(opt.estimator, opt.step, nominal)
    return plant, sensor, estimator, observer, controller, servo, HeightReference(opt.reference)


def run_closed_loop(options: LoopOptions = LoopOptions()) -> dict:
    """Run the loop of the module docstring and return the sampled signals.

    Parameters
    ----------
    options : LoopOptions

    Returns
    -------
    dict of ndarray
        Keys :data:`RESULT_KEYS`, each of length N + 1 (t_0 .. t_N), SI units (rad). The flaps at
        t_k are those applied over [t_k, t_{k+1}]; dist_* is the plant's true lumped disturbance.

    Raises
    ------
    foilsim.plant.PlantDiverged
        If the craft leaves the plant's envelope.
    """
    if not isinstance(options, LoopOptions):
        raise ValueError(f"run_closed_loop: options must be LoopOptions, got {options!r}")
    opt = options
    plant, sensor, estimator, observer, controller, servo, reference = _build(opt)
    n, h, n_sub = opt.n_steps, opt.step, opt.n_sub
    # one tuple per sample, in RESULT_KEYS order (arrays built at the end); every component is
    # called through its Python-float form (step_values, output_values, evaluate_values: the
    # same operations as step / outputs / evaluate, without the arrays and records)
    rows = []
    # t0: the sampled components have not sampled yet (their FMU outputs hold their start
    # values, 0): d_hat_0 = 0, cmd_0 = 0, so flap_0 = actuator(0).
    act = servo.evaluate(np.zeros(2))
    f0, f1 = flap = tuple(act.flap.tolist())
    # the excess the controller asks for: the servo's, or the position saturation of the command
    position = controller.excess_source == "position"
    limit_excess = servo.limit_excess_values
    excess = tuple((act.limit_excess if position else act.excess).tolist())
    z, th, z_dot, q, _, dist_z, dist_th, eta, _ = plant.output_values(flap)
    (zr, thr), _, _ = reference.evaluate_values(0.0)
    rows.append((0.0, z, th, z_dot, q, zr, thr, dist_z, dist_th, 0.0, 0.0, 0.0, 0.0, f0, f1,
                 0.0, 0.0, 0.0, eta, *(0.0,) * 9))  # sensor and estimator start values
    advance, outputs, evaluate = plant.advance, plant.output_values, reference.evaluate_values
    measure, measure_acc, observe = sensor.step, sensor.step_acc_z, observer.step_values
    estimate = estimator.step
    control, actuate, append = controller.step_values, servo.step_values, rows.append
    for k in range(1, n + 1):
        advance(flap, n_sub)
        t = k * h
        z, th, z_dot, q, _, dist_z, dist_th, eta, z_ddot = outputs(flap)
        ref, ref_dot, ref_ddot = evaluate(t)
        meas = measure((z, th, z_dot, q))
        acc = measure_acc(z_ddot)
        e_z, e_th, e_zd, e_q, _, _ = estimate(meas, flap, acc)
        x1, x2 = (e_z, e_th), (e_zd, e_q)
        d_hat = observe(x1, x2, flap, ref, ref_dot, ref_ddot)
        c0, c1, s0, s1, gain = control(x1, x2, ref, ref_dot, ref_ddot, d_hat, excess)
        f0, f1, e0, e1 = actuate((c0, c1), h)
        flap, excess = (f0, f1), (limit_excess((c0, c1)) if position else (e0, e1))
        append((t, z, th, z_dot, q, ref[0], ref[1], dist_z, dist_th, d_hat[0], d_hat[1], c0, c1,
                f0, f1, s0, s1, gain, eta, *meas, acc, e_z, e_th, e_zd, e_q))
    table = np.array(rows, dtype=float)
    return {key: np.ascontiguousarray(table[:, i]) for i, key in enumerate(RESULT_KEYS)}


def metrics(result: dict, t_start: float = 20.0) -> dict:
    """The metrics of :mod:`foilsim.metrics` (paper eq 38, flap rates, ...) over t >= t_start.

    Parameters
    ----------
    result : dict
        Output of :func:`run_closed_loop` (the columns of :data:`foilsim.metrics.IN_PROCESS`).
    t_start : float
        Start of the window [s] (docs/model.md section 8: 20 s, excludes the start-up transient).

    Returns
    -------
    dict of float
        :func:`foilsim.metrics.metric_names` (regulation, no zone fractions), names and units
        of :data:`foilsim.metrics.METRICS`.
    """
    t = np.asarray(result["time"])
    if np.count_nonzero(t >= t_start - TIME_TOL) < 2:
        raise ValueError(
            f"metrics: t_start = {t_start!r} s leaves fewer than 2 samples (run ends at "
            f"{t[-1]!r} s)"
        )
    return batch_metrics(result, MetricSettings(window_start=t_start), IN_PROCESS)


def compare(variants: dict, t_start: float = 20.0) -> dict:
    """Run several loop variants and return their :func:`metrics` (the report's tables).

    Parameters
    ----------
    variants : dict
        name -> LoopOptions.
    t_start : float
        Start of the metric window [s].

    Returns
    -------
    dict
        name -> metrics dict, or name -> {"diverged": message} if the plant left its envelope.
    """
    out = {}
    for name, opt in variants.items():
        try:
            out[name] = metrics(run_closed_loop(opt), t_start)
        except PlantDiverged as exc:
            out[name] = {"diverged": str(exc)}
    return out
