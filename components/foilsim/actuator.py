"""Fore/aft flap servo with position limit, optional rate limit and first-order lag (paper eq 17).

Paper eq (17): the applied flap angle is the saturated command,

    delta_i = sat(u_i) = min(max(u_i, -limit_i), +limit_i),   i in {fore, aft},

with symmetric limits (paper Sec. 4.1: +-45 deg on both flaps). Beyond the paper (docs/model.md
section 4: scenarios where saturation really bites) the servo may also have

- a first-order lag  T delta_dot = u - delta  (``time_constant`` T > 0), and
- a slew-rate limit  |delta_dot| <= r  (``rate_limit`` r > 0).

Per macro step h, with the command u held (zero-order hold), the update is, in this order:

    1. lag (exact discretisation):  y = u + (delta_k - u) exp(-h/T)      (y = u when T = 0)
    2. rate limit:                  y = delta_k + clip(y - delta_k, -r h, +r h)   (skipped if r = 0)
    3. position limit:              delta_{k+1} = clip(y, -limit, +limit)

Why this order: it follows the signal path of an electro-hydraulic servo. The lag is the closed
position loop's bandwidth, the rate limit is the valve flow limit acting on the piston velocity the
loop asks for, and the mechanical stop acts last on the piston position. Applying the position
limit last guarantees |delta| <= limit whatever the other two do, and it cannot break the rate
bound: delta_k is already inside the limits, so clipping y towards the interval only shortens the
move. The lag is driven by the raw command (a proportional servo commanded beyond its stop drives
into the stop), but its state is the applied (clipped) angle, so the actuator itself holds no
hidden wound-up state. With both a lag and a rate limit the per-step composition is a macro-step
approximation of the rate-limited lag (exact when only one of the two is active).

Outputs: the applied angles delta [rad], the servo excess delta - u [rad] (it includes the lag
and rate-limit error when T > 0 or r > 0), the position-saturation excess
sat(u) - u = clip(u, -limit, +limit) - u [rad] (the paper's Delta u = delta - u of eqs 17-18 with
delta = sat(u): only the mechanical stop counts) and a saturation flag per flap (position limit
or rate limit active during the step). Which excess the anti-windup compensator gets is the
controller's choice (``foilsim.afontsmc.AntiWindupGains.excess``). With the ideal servo the two
excesses are the same numbers (delta = sat(u)).

Signs (docs/model.md section 2): u = [flap_fore, flap_aft] in rad, positive flap = more lift.

Ideal servo (T = 0 and r = 0, the defaults): delta = sat(u) at the same instant, i.e. direct
feedthrough (:attr:`FlapServo.feedthrough`, :meth:`FlapServo.evaluate`). Otherwise the applied
angle depends only on the state, and the command acts over the following step.

The servo is time-invariant: it keeps no clock. Its evolving state is the applied angles and the
saturation flags of the last step (:meth:`FlapServo.get_state`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from foilsim.declarations import parameter
from foilsim.pairs import fast_pair

__all__ = ["ActuatorOutputs", "ActuatorParameters", "FlapServo", "FLAP_NAMES"]

FLAP_NAMES = ("fore", "aft")
"""Order of the two flaps in every array of this module (docs/model.md section 2)."""

_MAX_LIMIT = 0.5 * math.pi


@dataclass(frozen=True)
class ActuatorParameters:
    """Parameters of the flap servo (each declared once: unit, default, source).

    Attributes
    ----------
    limit_fore : float
        Position limit of the fore flap, symmetric +-limit [rad]. Default 45 deg (paper Sec. 4.1,
        eq 17). Allowed (0, pi/2].
    limit_aft : float
        Position limit of the aft flap [rad]. Default 45 deg (paper Sec. 4.1). Allowed (0, pi/2].
    rate_limit : float
        Slew-rate limit of both flaps [rad/s]. Default 0 = off (paper: none); > 0 enables it
        (docs/model.md section 4, saturation scenarios). Allowed [0, inf).
    time_constant : float
        First-order servo lag T [s]. Default 0 = ideal servo (paper: none). Allowed [0, inf).
    """

    limit_fore: float = parameter(math.radians(45.0), "rad", (1e-4, math.pi / 2),
                                  "fore flap position limit (+-)", "paper Sec. 4.1 (+-45 deg)")
    limit_aft: float = parameter(math.radians(45.0), "rad", (1e-4, math.pi / 2),
                                 "aft flap position limit (+-)", "paper Sec. 4.1 (+-45 deg)")
    rate_limit: float = parameter(0.0, "rad/s", (0.0, 100.0), "flap rate limit; 0 = none",
                                  "docs/model.md section 4 (saturation scenarios)")
    time_constant: float = parameter(0.0, "s", (0.0, 10.0), "first-order servo lag; 0 = ideal",
                                     "docs/model.md section 1")

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"ActuatorParameters.{f.name} = {value!r}: must be a real number")
            if not math.isfinite(value):
                raise ValueError(f"ActuatorParameters.{f.name} = {value!r}: must be finite")
        for name in ("limit_fore", "limit_aft"):
            value = getattr(self, name)
            if not 0.0 < value <= _MAX_LIMIT:
                raise ValueError(
                    f"ActuatorParameters.{name} = {value!r} rad: allowed range is (0, pi/2] rad"
                )
        if self.rate_limit < 0.0:
            raise ValueError(
                f"ActuatorParameters.rate_limit = {self.rate_limit!r} rad/s: allowed range is "
                "[0, inf) (0 = no rate limit)"
            )
        if self.time_constant < 0.0:
            raise ValueError(
                f"ActuatorParameters.time_constant = {self.time_constant!r} s: allowed range is "
                "[0, inf) (0 = ideal servo)"
            )

    @property
    def limits(self) -> np.ndarray:
        """[limit_fore, limit_aft] [rad]."""
        return np.array([self.limit_fore, self.limit_aft])

    @property
    def feedthrough(self) -> bool:
        """True for the ideal servo (no lag, no rate limit): applied = sat(cmd) instantly."""
        return self.time_constant == 0.0 and self.rate_limit == 0.0


@dataclass(frozen=True)
class ActuatorOutputs:
    """Servo outputs (arrays ordered [fore, aft]).

    Attributes
    ----------
    flap : ndarray, shape (2,)
        Applied flap angles delta [rad].
    excess : ndarray, shape (2,)
        delta - u, applied minus commanded [rad] (the servo excess: lag, rate and position limit).
    limit_excess : ndarray, shape (2,)
        sat(u) - u, the position-saturation excess of the command [rad] (paper eqs 17-18).
    saturated : tuple of 2 bool
        Position limit or rate limit active, per flap.
    position_limited : tuple of 2 bool
        Position limit active (the angle is held at the stop), per flap.
    rate_limited : tuple of 2 bool
        Rate limit active, per flap.
    """

    flap: np.ndarray
    excess: np.ndarray
    limit_excess: np.ndarray
    saturated: tuple[bool, bool]
    position_limited: tuple[bool, bool]
    rate_limited: tuple[bool, bool]


def _check_cmd(cmd) -> np.ndarray:
    c = np.asarray(cmd, dtype=float).reshape(-1)
    if c.shape != (2,):
        raise ValueError(
            f"FlapServo: cmd must hold 2 values [cmd_fore, cmd_aft] (rad), got shape "
            f"{np.shape(cmd)}"
        )
    for i, name in enumerate(FLAP_NAMES):
        if not math.isfinite(c[i]):
            raise ValueError(f"FlapServo: cmd_{name} = {c[i]!r} rad: must be finite")
    return c


def _cmd_pair(cmd) -> tuple[float, float]:
    """:func:`_check_cmd` as two Python floats (fast path: :func:`foilsim.pairs.fast_pair`)."""
    pair = fast_pair(cmd)
    if pair is not None:
        return pair
    a, b = _check_cmd(cmd).tolist()  # the checked path (raises with the message)
    return a, b


def _clip(x: float, limit: float) -> float:
    """np.clip(x, -limit, limit) of one float (limit > 0)."""
    return min(max(x, -limit), limit)


class FlapServo:
    """Saturating fore/aft flap servo (paper eq 17, plus optional rate limit and lag).

    Parameters
    ----------
    params : ActuatorParameters
        Limits, rate limit and time constant.
    initial : sequence of 2 floats
        Initial applied angles [fore, aft] [rad], within the limits (default 0, 0).

    Notes
    -----
    State (:meth:`get_state`): applied angles and the saturation flags of the last step. Call
    :meth:`step` once per macro step with the command held over it.
    """

    def __init__(self, params: ActuatorParameters = ActuatorParameters(), initial=(0.0, 0.0)):
        if not isinstance(params, ActuatorParameters):
            raise ValueError(f"FlapServo: params must be ActuatorParameters, got {params!r}")
        self.params = params
        self._limits = params.limits
        init = np.asarray(initial, dtype=float).reshape(-1)
        if init.shape != (2,):
            raise ValueError(f"FlapServo: initial needs 2 values [fore, aft], got {initial!r}")
        for i, name in enumerate(FLAP_NAMES):
            if not (math.isfinite(init[i]) and abs(init[i]) <= self._limits[i]):
                raise ValueError(
                    f"FlapServo: initial flap_{name} = {init[i]!r} rad: allowed range is "
                    f"[-{self._limits[i]!r}, {self._limits[i]!r}] rad"
                )
        self._initial = init.copy()
        self._lim = tuple(self._limits.tolist())  # per-step copies as Python floats
        self._feedthrough = params.feedthrough
        self.reset()

    # -- state -----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial angles, flags cleared."""
        self._flap = tuple(self._initial.tolist())  # applied angles, Python floats
        self._pos = [False, False]
        self._rate = [False, False]

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable; floats round-trip exactly)."""
        return {
            "flap": [float(v) for v in self._flap],
            "position_limited": [bool(v) for v in self._pos],
            "rate_limited": [bool(v) for v in self._rate],
        }

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        flap = np.array([float(v) for v in state["flap"]])
        if flap.shape != (2,) or not np.all(np.abs(flap) <= self._limits):
            raise ValueError(
                f"FlapServo.set_state: flap = {state['flap']!r} must hold 2 angles within "
                f"+-{self._limits.tolist()} rad"
            )
        self._flap = tuple(flap.tolist())
        self._pos = [bool(v) for v in state["position_limited"]]
        self._rate = [bool(v) for v in state["rate_limited"]]

    @property
    def feedthrough(self) -> bool:
        """True when ideal (time_constant == 0 and rate_limit == 0): applied = sat(cmd) now."""
        return self.params.feedthrough

    @property
    def saturated(self) -> tuple[bool, bool]:
        """Per flap, a limit (position or rate) acted in the last :meth:`step` (the
        ``saturated`` flags of its :class:`ActuatorOutputs`)."""
        (p0, p1), (r0, r1) = self._pos, self._rate
        return p0 or r0, p1 or r1

    @property
    def flap(self) -> np.ndarray:
        """Applied angles [fore, aft] [rad] (a copy)."""
        return np.array(self._flap)

    @property
    def flap_values(self) -> tuple[float, float]:
        """Applied angles (fore, aft) [rad] as Python floats (the state, no copy to arrays)."""
        return self._flap

    # -- evaluation --------------------------------------------------------------------------------
    def _outputs(self, flap, cmd, pos, rate) -> ActuatorOutputs:
        """Outputs from pairs of floats (flap, cmd) and pairs of flags."""
        f0, f1 = flap
        (p0, p1), (r0, r1) = pos, rate  # Python bools
        return ActuatorOutputs(
            flap=np.array([f0, f1]),
            excess=np.array([f0 - cmd[0], f1 - cmd[1]]),
            limit_excess=np.array(self.limit_excess_values(cmd)),
            saturated=(p0 or r0, p1 or r1),
            position_limited=(p0, p1),
            rate_limited=(r0, r1),
        )

    def evaluate(self, cmd) -> ActuatorOutputs:
        """Outputs at the current instant for command ``cmd``, without changing the state.

        Ideal servo: flap = sat(cmd) (eq 17), flags = position limit active. Otherwise the flap
        is the current state (no feedthrough), excess = flap - cmd, and the flags are those of
        the last step. limit_excess = sat(cmd) - cmd in both cases.

        Parameters
        ----------
        cmd : array_like, shape (2,)
            Commanded angles [cmd_fore, cmd_aft] [rad], finite.
        """
        c = _cmd_pair(cmd)
        if self._feedthrough:
            l0, l1 = self._lim
            c0, c1 = c
            flap = (_clip(c0, l0), _clip(c1, l1))
            pos = (abs(c0) > l0, abs(c1) > l1)
            return self._outputs(flap, c, pos, (False, False))
        return self._outputs(self._flap, c, self._pos, self._rate)

    def evaluate_values(self, cmd) -> tuple:
        """:meth:`evaluate` as Python floats and flags: (flap_fore, flap_aft, excess_fore,
        excess_aft, limit_excess_fore, limit_excess_aft, saturated_fore, saturated_aft), the
        same operations (the FMU's live outputs, without arrays)."""
        c0, c1 = _cmd_pair(cmd)
        l0, l1 = self._lim
        s0, s1 = _clip(c0, l0), _clip(c1, l1)
        if self._feedthrough:
            f0, f1, sat0, sat1 = s0, s1, abs(c0) > l0, abs(c1) > l1
        else:
            (f0, f1), (sat0, sat1) = self._flap, self.saturated
        return f0, f1, f0 - c0, f1 - c1, s0 - c0, s1 - c1, sat0, sat1

    def step(self, cmd, h: float) -> ActuatorOutputs:
        """Advance over a macro step of length h [s] with ``cmd`` held; return the new outputs.

        Parameters
        ----------
        cmd : array_like, shape (2,)
            Commanded angles [cmd_fore, cmd_aft] [rad], finite.
        h : float
            Step length [s], finite and > 0.

        Returns
        -------
        ActuatorOutputs
            At the end of the step (excess relative to ``cmd``).
        """
        c = _cmd_pair(cmd)
        self.step_values(c, h)
        return self._outputs(self._flap, c, self._pos, self._rate)

    def limit_excess_values(self, cmd) -> tuple[float, float]:
        """Position-saturation excess sat(cmd) - cmd per flap [rad] (eqs 17-18), Python floats.

        A pure function of the command and the limits (no state): 0 inside the limits, the
        distance to the stop (opposite sign to the command) beyond them.
        """
        c0, c1 = _cmd_pair(cmd)
        l0, l1 = self._lim
        return _clip(c0, l0) - c0, _clip(c1, l1) - c1

    def step_values(self, cmd, h: float) -> tuple[float, float, float, float]:
        """:meth:`step` as Python floats: (flap_fore, flap_aft, excess_fore, excess_aft)."""
        c = _cmd_pair(cmd)
        if isinstance(h, bool) or not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise ValueError(f"FlapServo.step: h = {h!r} s: must be finite and > 0")
        # per flap on Python floats, the same operations as the array form of the docstring
        p = self.params
        c0, c1 = c
        d0, d1 = self._flap
        if p.time_constant > 0.0:
            decay = math.exp(-h / p.time_constant)
            y0, y1 = c0 + (d0 - c0) * decay, c1 + (d1 - c1) * decay
        else:
            y0, y1 = c0, c1
        rate = [False, False]
        if p.rate_limit > 0.0:
            max_move = p.rate_limit * h
            m0, m1 = y0 - d0, y1 - d1
            rate = [abs(m0) > max_move, abs(m1) > max_move]
            y0, y1 = d0 + _clip(m0, max_move), d1 + _clip(m1, max_move)
        l0, l1 = self._lim
        self._pos = [abs(y0) > l0, abs(y1) > l1]
        f0, f1 = self._flap = (_clip(y0, l0), _clip(y1, l1))
        self._rate = rate
        return f0, f1, f0 - c0, f1 - c1
