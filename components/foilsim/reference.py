"""Desired heave and pitch with analytic derivatives (paper Sec. 4.2, tracking cases 1-2).

Two modes:

- ``regulation``: x_d = [z_d, theta_d] = 0 and all derivatives 0 (paper Secs 4.1-4.2,
  x_d = [0, 0]).
- ``tanh_step``: a smooth step per channel,

      r(t)       = offset + A tanh(s),             s = (t - t0) / width
      r_dot(t)   = (A / width) sech^2(s)
      r_ddot(t)  = -2 (A / width^2) sech^2(s) tanh(s)

  The paper's cases are z_d = 0.1 tanh((t - 30)/0.1) (case 1) and 0.1 tanh((t - 50)/0.1)
  (case 2): A = 0.1 m, t0 = 30 or 50 s, width = 0.1 s. The step goes from offset - A to
  offset + A (it is already offset - A at t = 0 when t0 >> width; offset at t = t0).

Units: z in m (DOWN positive, docs/model.md section 2), theta in rad (bow up positive), t in s.

Sign: with z pointing DOWN, a positive z_d means the craft is asked to go DEEPER. The paper speaks
of a desired "sailing height" and does not fix the sign of its z axis for this case; the default
z_amplitude = +0.1 m reproduces the paper's formula literally in our z-down axes (from 0.1 m above
to 0.1 m below the trim depth). Use z_amplitude = -0.1 m for a rise of 0.2 m (docs/decisions).

sech is evaluated as 2 exp(-|s|) / (1 + exp(-2|s|)), which does not overflow far from the step
(cosh would) and keeps full relative accuracy in the tails where 1 - tanh^2 would cancel; tanh
is math.tanh.

No evolving state: the reference is a pure function of time. :class:`HeightReference` still
offers get_state/set_state/reset (empty) so every component has the same interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from foilsim.declarations import parameter

__all__ = ["MODES", "HeightReference", "ReferenceParameters", "tanh_step"]

MODES = ("regulation", "tanh_step")
"""Allowed values of :attr:`ReferenceParameters.mode`."""

_MAX_THETA = 0.5 * math.pi


def tanh_step(t: float, amplitude: float, step_time: float, width: float, offset: float = 0.0):
    """Smooth step offset + A tanh((t - t0)/width) and its first two time derivatives.

    Parameters
    ----------
    t : float
        Time [s].
    amplitude : float
        A, half the step height [signal unit].
    step_time : float
        t0, centre of the step [s].
    width : float
        Time scale of the step [s], > 0.
    offset : float
        Value at t0 [signal unit].

    Returns
    -------
    (r, r_dot, r_ddot) : tuple of float
        Value, first derivative [unit/s] and second derivative [unit/s^2].
    """
    s = (t - step_time) / width
    e = math.exp(-abs(s))
    th = math.tanh(s)
    sech = 2.0 * e / (1.0 + e * e)
    sech2 = sech * sech
    return (
        offset + amplitude * th,
        amplitude / width * sech2,
        -2.0 * amplitude / (width * width) * sech2 * th,
    )


def _check_real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"ReferenceParameters.{name} = {value!r}: must be a real number")
    if not math.isfinite(value):
        raise ValueError(f"ReferenceParameters.{name} = {value!r}: must be finite")
    return float(value)


@dataclass(frozen=True)
class ReferenceParameters:
    """Parameters of the heave/pitch reference (each declared once: unit, default, source).

    Attributes
    ----------
    mode : str
        'regulation' (all zero; paper Secs 4.1-4.2) or 'tanh_step' (paper Sec. 4.2 cases 1-2).
        Default 'regulation'.
    z_amplitude : float
        A_z [m], half the heave step; + = deeper (z down). Default 0.1 (paper case 1). Finite.
    z_step_time : float
        t0_z [s]. Default 30 (paper case 1; case 2 uses 50). Finite.
    z_width : float
        Time scale of the heave step [s]. Default 0.1 (paper cases 1-2). Allowed (0, inf).
    z_offset : float
        Heave reference at t0_z [m]. Default 0 (paper). Finite.
    theta_amplitude : float
        A_theta [rad], half the pitch step; + = bow up. Default 0 (paper: pitch regulated to 0).
    theta_step_time : float
        t0_theta [s]. Default 30 (same as heave; irrelevant while theta_amplitude = 0).
    theta_width : float
        Time scale of the pitch step [s]. Default 0.1 (as heave). Allowed (0, inf).
    theta_offset : float
        Pitch reference at t0_theta [rad]. Default 0 (paper).

    Notes
    -----
    |theta_offset| + |theta_amplitude| must stay below pi/2 rad: the nominal model divides by
    cos(theta) (``foilsim.plant.nominal_model``).
    """

    mode: str = parameter("regulation", "1", None, "regulation (all zero) or tanh step",
                          "paper Secs 4.1-4.2", choices=MODES)
    z_amplitude: float = parameter(0.1, "m", (-2.0, 2.0), "heave step half-height (+ = deeper)",
                                   "paper Sec. 4.2 case 1")
    z_step_time: float = parameter(30.0, "s", (-1e9, 1e9), "time of the heave step",
                                   "paper Sec. 4.2 (case 1: 30 s, case 2: 50 s)")
    z_width: float = parameter(0.1, "s", (1e-6, 1e4), "time scale of the heave step",
                               "paper Sec. 4.2")
    z_offset: float = parameter(0.0, "m", (-2.0, 2.0), "heave reference at the step time")
    theta_amplitude: float = parameter(0.0, "rad", (-0.5, 0.5), "pitch step half-height "
                                       "(+ = bow up)")
    theta_step_time: float = parameter(30.0, "s", (-1e9, 1e9), "time of the pitch step")
    theta_width: float = parameter(0.1, "s", (1e-6, 1e4), "time scale of the pitch step")
    theta_offset: float = parameter(0.0, "rad", (-0.5, 0.5), "pitch reference at the step time")

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(
                f"ReferenceParameters.mode = {self.mode!r}: allowed values are {MODES}"
            )
        for name in (
            "z_amplitude",
            "z_step_time",
            "z_width",
            "z_offset",
            "theta_amplitude",
            "theta_step_time",
            "theta_width",
            "theta_offset",
        ):
            _check_real(name, getattr(self, name))
        for name in ("z_width", "theta_width"):
            value = getattr(self, name)
            if not value > 0.0:
                raise ValueError(
                    f"ReferenceParameters.{name} = {value!r} s: allowed range is (0, inf)"
                )
        span = abs(self.theta_offset) + abs(self.theta_amplitude)
        if not span < _MAX_THETA:
            raise ValueError(
                f"ReferenceParameters: |theta_offset| + |theta_amplitude| = {span!r} rad: "
                "allowed range is [0, pi/2) rad (nominal model divides by cos(theta))"
            )


_ZERO_PAIRS = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))


class HeightReference:
    """Reference x_d = [z_d, theta_d] with x_d_dot and x_d_ddot as pure functions of time.

    Parameters
    ----------
    params : ReferenceParameters
        Mode and step shapes.
    """

    def __init__(self, params: ReferenceParameters = ReferenceParameters()):
        if not isinstance(params, ReferenceParameters):
            raise ValueError(f"HeightReference: params must be ReferenceParameters, got {params!r}")
        self.params = params

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference and its derivatives at time t.

        Parameters
        ----------
        t : float
            Time [s], finite.

        Returns
        -------
        ref, ref_dot, ref_ddot : ndarray, shape (2,) each
            [z_d (m), theta_d (rad)], their first [m/s, rad/s] and second [m/s^2, rad/s^2]
            derivatives.
        """
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise ValueError(f"HeightReference.evaluate: t = {t!r} s: must be a finite number")
        p = self.params
        if p.mode == "regulation":
            return np.zeros(2), np.zeros(2), np.zeros(2)
        z = tanh_step(t, p.z_amplitude, p.z_step_time, p.z_width, p.z_offset)
        th = tanh_step(t, p.theta_amplitude, p.theta_step_time, p.theta_width, p.theta_offset)
        return (
            np.array([z[0], th[0]]),
            np.array([z[1], th[1]]),
            np.array([z[2], th[2]]),
        )

    def evaluate_values(self, t: float) -> tuple:
        """:meth:`evaluate` as three pairs of Python floats (ref, ref_dot, ref_ddot)."""
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise ValueError(f"HeightReference.evaluate: t = {t!r} s: must be a finite number")
        p = self.params
        if p.mode == "regulation":
            return _ZERO_PAIRS
        z = tanh_step(t, p.z_amplitude, p.z_step_time, p.z_width, p.z_offset)
        th = tanh_step(t, p.theta_amplitude, p.theta_step_time, p.theta_width, p.theta_offset)
        return ((float(z[0]), float(th[0])), (float(z[1]), float(th[1])),
                (float(z[2]), float(th[2])))

    # -- uniform component interface: there is no evolving state ------------------------------
    def get_state(self) -> dict:
        """Empty: the reference has no evolving state."""
        return {}

    def set_state(self, state: dict) -> None:
        """Accepts only the empty state of :meth:`get_state`."""
        if state:
            raise ValueError(f"HeightReference.set_state: expected an empty state, got {state!r}")

    def reset(self) -> None:
        """Nothing to reset."""
