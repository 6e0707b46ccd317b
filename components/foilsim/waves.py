"""Long-crested irregular sea acting on the two foils of the FSHC (docs/model.md section 4).

Deep water, linear (Airy) superposition of N regular components drawn from a seed. The paper
(Niu et al. 2025, Sec. 4.1) only names the sea state (Hs = 1.5 m, encounter angle 60 deg) and refers
to Liu et al. (2019b) for the wave model; the lumped disturbance d_1 of its eq (10) is what this
module produces. Every choice below is recorded in docs/decisions.md (waves section).

Spectrum (ITTC one-parameter / Pierson-Moskowitz form), g = 9.81 m/s^2:

    S(omega) = 8.1e-3 g^2 / omega^5 * exp(-3.11 / (Hs^2 omega^4))      [m^2 s/rad]

peak omega_p = (4 * 3.11 / (5 Hs^2))^(1/4) (1.025 rad/s at Hs = 1.5 m), zeroth moment
m0 = integral_0^inf S = 8.1e-3 g^2 / (4 * 3.11) Hs^2 = 1.0026 Hs^2/16 (the ITTC constants are
rounded).

Components j = 0..N-1 (``numpy.random.default_rng(seed)``; first N uniforms for the frequencies,
then N phases): equal bins of width d_omega = (omega_max - omega_min)/N, omega_j = omega_min +
(j + u_j) d_omega with u_j ~ U[0, 1), phase eps_j ~ U[0, 2 pi),

    A_j = sqrt(2 S(omega_j) d_omega)    [m],       k_j = omega_j^2 / g    [rad/m],
    omega_e,j = omega_j - k_j U cos(chi)    [rad/s]   (sign kept: following seas give omega_e < 0).

Encounter angle chi (Fossen): 0 following seas, pi/2 beam, pi head. A point x metres forward of the
CG moves with the craft; its distance along the wave direction is (U t + x) cos(chi), so every
component is seen with the phase

    phi_j(t, x) = omega_e,j t - k_j x cos(chi) + eps_j.

Sign convention (the formula for w_i of docs/model.md section 4 is the contract; eta is made
consistent with it):

    eta(t, x) = sum_j A_j cos(phi_j(t, x))                                   [m], positive UP
    w_i(t)    = -sum_j A_j omega_j exp(-k_j h) sin(phi_j(t, x_i))            [m/s], positive UP

w_i is the vertical orbital velocity of the water, positive UP (opposite to body z), at depth h
below the mean free surface. It is the Airy velocity: at h = 0 it equals the earth-fixed time
derivative of the elevation, d(eta)/dt at a fixed point = (d/dt - U d/dx) eta(t, x) in the craft
frame (not the derivative seen by the moving craft, which has omega_e in place of omega).

Why positive UP: water rising through a foil raises its angle of attack by w_i/U, i.e. acts like
the craft sinking at w_i, and the normalized heave equation damps body velocity w (down) with
-a1 w. So the wave term is -a1 w_i: rising water pushes the craft up (negative dZ, z is down). That
is the sign of the dZ below (docs/model.md section 4); with w_i positive down it would be reversed.

Disturbances in the normalized equations of docs/model.md section 3 (right-hand sides of w_dot + a3
q_dot = ... + dZ and b1 w_dot + q_dot = ... + dM; they are NOT the lumped d_w of paper eq (10),
which the plant derives through the mass matrix and the kinematics):

    dZ = -a1 (phi_f w_f + phi_a w_a)                                  [m/s^2]
    dM =  a1 (phi_f rho_f w_f - phi_a rho_a w_a),  rho_f = -b6/a6, rho_a = b7/a7   [rad/s^2]

with lift-slope shares phi_f, phi_a of the fore and aft foils and w_f, w_a the orbital velocities at
x_fore and x_aft. Rising water at the fore foil pitches the bow up (dM > 0), at the aft foil down.
In beam seas (cos chi = 0) w_f = w_a and dM is a1 (phi_f rho_f - phi_a rho_a) w = 6e-5 a1 w: the
nominal shares balance the foil lift moment about the CG, so dM nearly cancels.

Quasi-steady lift (no Sears attenuation), constant foil depth ``foil_depth``, no horizontal orbital
velocity: the optional refinements of docs/model.md section 4 are not implemented.

The wave field has NO evolving state: every output is a pure function of the time argument, the
:class:`SeaState` (seed included) and the lever coefficients, all fixed at construction. The FMU
state of a plant using it therefore needs nothing from this module beyond its parameters.

Arithmetic: the per-component setup uses ``math`` per element and numpy elementwise + - * / sqrt
only; every sum over the components is the C kernel's (``foilsim.kernel``: ``phase_sums`` and
``wave_grid``, j = 0 .. N-1 in order, sin/cos from the C library). So the values do not depend
on the CPU features numpy or its BLAS choose (tests/unit/test_plant_reproducible.py).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from foilsim.kernel import KERNEL, doubles, out_doubles

__all__ = ["GRAVITY", "GRID_TABLE", "SeaState", "WaveField", "ittc_spectrum",
           "ittc_peak_frequency"]

GRAVITY = 9.81
"""Gravity g [m/s^2] (ITTC spectrum and deep-water dispersion; docs/model.md section 4)."""

GRID_TABLE = 32
"""Rows K of the short phasor table of :meth:`WaveField.disturbance_grid` [-] (grid index m =
a K + b): one row of N sines and cosines per K grid points, and a K-row table per grid spacing
(at most ``KERNEL.GRID_MAX_TABLE``)."""

_ITTC_A = 8.1e-3 * (GRAVITY * GRAVITY)  # [m^2 rad^4 / s^5]: 8.1e-3 g^2, ITTC / Pierson-Moskowitz
_ITTC_B = 3.11  # [m^2 rad^4 / s^4]: B = 3.11 / Hs^2 in exp(-B / omega^4)
_EXP_UNDERFLOW = 745.0  # exp(-x) == 0.0 in float64 for x > 745: avoids inf * 0 at omega -> 0


def _check_hs(hs, where: str) -> float:
    if isinstance(hs, bool) or not isinstance(hs, numbers.Real) or not math.isfinite(hs) or hs < 0:
        raise ValueError(f"{where}: significant wave height = {hs!r} m; allowed range [0, inf)")
    return float(hs)


def ittc_spectrum(omega, hs):
    """ITTC one-parameter wave spectrum S(omega) (docs/model.md section 4).

    S(omega) = 8.1e-3 g^2 / omega^5 * exp(-3.11 / (hs^2 omega^4)), g = 9.81 m/s^2.

    Parameters
    ----------
    omega : float or array_like
        Wave frequency [rad/s], >= 0 (S(0) = 0, the limit).
    hs : float
        Significant wave height [m], >= 0 (0 = calm: S = 0 everywhere).

    Returns
    -------
    float or ndarray
        Spectral density [m^2 s/rad]; a float for scalar ``omega``, else an array of its shape.

    Raises
    ------
    ValueError
        If ``hs`` is negative or not finite, or any ``omega`` is negative or not finite.
    """
    hs = _check_hs(hs, "ittc_spectrum")
    w = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        bad = float(w[~(np.isfinite(w) & (w >= 0.0))].ravel()[0])
        raise ValueError(f"ittc_spectrum: omega = {bad!r} rad/s; allowed range [0, inf)")
    b = _ITTC_B / (hs * hs) if hs > 0.0 else 0.0
    s = np.array([_spectrum_value(v, b) for v in w.ravel().tolist()]).reshape(w.shape)
    return float(s) if s.ndim == 0 else s


def _spectrum_value(w: float, b: float) -> float:
    """A / w^5 exp(-b / w^4) on floats (0 for calm water, b = 0, and where exp underflows)."""
    if b == 0.0 or w == 0.0:
        return 0.0
    inv = 1.0 / w
    inv4 = (inv * inv) * (inv * inv)
    if math.isinf(inv4):
        return 0.0  # exp(-b/w^4) underflows long before
    x = b * inv4
    return 0.0 if x > _EXP_UNDERFLOW else _ITTC_A * (inv4 * inv) * math.exp(-x)


def ittc_peak_frequency(hs: float) -> float:
    """Peak frequency of :func:`ittc_spectrum`, omega_p = (4 * 3.11 / (5 hs^2))^(1/4) [rad/s].

    From dS/domega = 0: -5/omega + 4 B/omega^5 = 0 with B = 3.11/hs^2. 1.025 rad/s at hs = 1.5 m.

    Raises
    ------
    ValueError
        If ``hs`` is not finite and > 0 (calm water has no peak).
    """
    hs = _check_hs(hs, "ittc_peak_frequency")
    if hs == 0.0:
        raise ValueError("ittc_peak_frequency: significant wave height = 0.0 m; allowed (0, inf)")
    return (4.0 * _ITTC_B / (5.0 * hs**2)) ** 0.25


def _real(obj, name: str, value, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False,
          unit: str = "") -> None:
    """Raise ValueError unless ``value`` is a finite real within the (open/closed) range."""
    ok = (
        not isinstance(value, bool)
        and isinstance(value, numbers.Real)
        and math.isfinite(value)
        and (value > lo if lo_open else value >= lo)
        and (value < hi if hi_open else value <= hi)
    )
    if not ok:
        left = "(" if lo_open or math.isinf(lo) else "["
        right = ")" if hi_open or math.isinf(hi) else "]"
        rng = f"{left}{lo:g}, {hi:g}{right}"
        raise ValueError(f"{obj}.{name} = {value!r} {unit}; allowed range {rng} (finite)")


@dataclass(frozen=True)
class SeaState:
    """Sea state and foil geometry seen by the craft (docs/model.md section 4; paper Sec. 4.1).

    Every field: unit, default, source.

    Attributes
    ----------
    significant_wave_height : float
        Hs [m], default 1.5 (paper Sec. 4.1). Range [0, inf); 0 = calm water (all outputs 0).
    encounter_angle : float
        chi [rad], default pi/3 = 60 deg (paper Sec. 4.1); Fossen's convention: 0 following,
        pi/2 beam, pi head seas. Range [-2 pi, 2 pi] (an angle in degrees is caught as an error).
    speed : float
        Craft speed U [m/s], default 22.9 (paper Sec. 4 / docs/model.md section 3). Range [0, inf);
        must equal the plant's ``Coefficients.speed``.
    n_waves : int
        Number of components N, default 100 (docs/model.md section 4). Range [1, 100000].
    omega_min, omega_max : float
        Frequency band [rad/s], defaults 0.3 and 3.0 (docs/model.md section 4); 0 < omega_min <
        omega_max <= 100. The band holds 98.3 % of m0 at Hs = 1.5 m (docs/decisions.md).
    seed : int
        Seed of ``numpy.random.default_rng`` for frequencies and phases, default 0 (docs/model.md
        section 4). Range [0, 2^63).
    foil_depth : float
        Mean submergence h of both foils below the mean free surface [m], default 2.5 (docs/model.md
        section 4). Range (0, 100].
    x_fore, x_aft : float
        Foil positions forward of the CG [m], defaults 13.24 and -4.62 (docs/model.md section 3:
        spacing Ls = 17.86 m split 13.24 m fore / 4.62 m aft). Finite, x_fore > x_aft.
    phi_fore, phi_aft : float
        Lift-slope shares of the fore and aft foil, defaults 0.259 and 0.741 (docs/model.md section
        4). Each in [0, 1], summing to 1 within 1e-9.
    moment_scale : float
        Pitch-disturbance SENSITIVITY factor [1]: multiplies the wave pitch moment dM only (dZ
        unchanged), default 1 (the model). Range [0, 100]. Not part of the wave model: the fore
        and aft lift shares balance about the CG, so dM is about 25x smaller than the paper's
        pitch disturbance (docs/model.md section 4); scaling it shows how the pitch results move
        toward the paper's magnitudes. Never a default of a study.
    """

    significant_wave_height: float = 1.5
    encounter_angle: float = math.pi / 3.0
    speed: float = 22.9
    n_waves: int = 100
    omega_min: float = 0.3
    omega_max: float = 3.0
    seed: int = 0
    foil_depth: float = 2.5
    x_fore: float = 13.24
    x_aft: float = -4.62
    phi_fore: float = 0.259
    phi_aft: float = 0.741
    moment_scale: float = 1.0

    def __post_init__(self):
        c = "SeaState"
        _real(c, "significant_wave_height", self.significant_wave_height, 0.0, unit="m")
        _real(c, "encounter_angle", self.encounter_angle, -2 * math.pi, 2 * math.pi, unit="rad")
        _real(c, "speed", self.speed, 0.0, unit="m/s")
        for name, lo in (("n_waves", 1), ("seed", 0)):
            value = getattr(self, name)
            hi = 100_000 if name == "n_waves" else 2**63 - 1
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Integral)
                or not lo <= value <= hi
            ):
                raise ValueError(f"{c}.{name} = {value!r}; allowed: an integer in [{lo}, {hi}]")
        _real(c, "omega_min", self.omega_min, 0.0, 100.0, lo_open=True, unit="rad/s")
        _real(c, "omega_max", self.omega_max, self.omega_min, 100.0, lo_open=True, unit="rad/s")
        _real(c, "foil_depth", self.foil_depth, 0.0, 100.0, lo_open=True, unit="m")
        _real(c, "x_fore", self.x_fore, unit="m")
        _real(c, "x_aft", self.x_aft, -math.inf, self.x_fore, hi_open=True, unit="m")
        _real(c, "phi_fore", self.phi_fore, 0.0, 1.0)
        _real(c, "phi_aft", self.phi_aft, 0.0, 1.0)
        _real(c, "moment_scale", self.moment_scale, 0.0, 100.0)
        total = self.phi_fore + self.phi_aft
        if abs(total - 1.0) > 1e-9:
            raise ValueError(
                f"{c}: phi_fore + phi_aft = {total!r}; allowed: 1 within 1e-9 (lift-slope shares)"
            )


def _exp_each(values: np.ndarray) -> np.ndarray:
    """exp of every element with ``math.exp`` (the C library's, not numpy's dispatched one)."""
    return np.array([math.exp(v) for v in values.tolist()])


class WaveField:
    """Irregular long-crested sea: elevation, foil orbital velocities and dZ, dM (module docstring).

    Stateless: all outputs are pure functions of time; everything is precomputed here.

    Parameters
    ----------
    sea : SeaState
        Sea state, foil geometry and seed.
    coeffs : object, optional
        Anything with attributes a1, a6, a7, b6, b7 (normalized coefficients, docs/model.md section
        3), e.g. ``foilsim.plant.Coefficients``; default ``foilsim.plant.NOMINAL``. Needs a1 > 0,
        a6 != 0, a7 != 0; gives the lever factors rho_f = -b6/a6, rho_a = b7/a7.

    Raises
    ------
    ValueError
        If ``sea`` is not a SeaState or a coefficient is missing, not finite or out of range.
    """

    def __init__(self, sea: SeaState | None = None, coeffs=None):
        if sea is None:
            sea = SeaState()
        if not isinstance(sea, SeaState):
            raise ValueError(f"WaveField: sea = {sea!r}; allowed: a SeaState instance")
        if coeffs is None:
            from foilsim.plant import NOMINAL  # lazy: the plant module may import this one

            coeffs = NOMINAL
        values = {}
        for name in ("a1", "a6", "a7", "b6", "b7"):
            if not hasattr(coeffs, name):
                raise ValueError(f"WaveField: coeffs has no attribute {name!r}")
            values[name] = getattr(coeffs, name)
            _real("WaveField.coeffs", name, values[name])
        _real("WaveField.coeffs", "a1", values["a1"], 0.0, lo_open=True, unit="1/s")
        for name in ("a6", "a7"):
            if values[name] == 0.0:
                raise ValueError(f"WaveField.coeffs.{name} = 0.0 1/s^2; allowed: nonzero")
        self.sea = sea
        a1 = float(values["a1"])
        self.rho_fore = -float(values["b6"]) / float(values["a6"])
        self.rho_aft = float(values["b7"]) / float(values["a7"])

        n = int(sea.n_waves)
        rng = np.random.default_rng(int(sea.seed))
        self.d_omega = (sea.omega_max - sea.omega_min) / n
        jitter = rng.random(n)
        self.omega = sea.omega_min + (np.arange(n) + jitter) * self.d_omega
        self.phase = rng.uniform(0.0, 2.0 * np.pi, n)
        hs = float(sea.significant_wave_height)
        self.amplitude = np.sqrt(2.0 * ittc_spectrum(self.omega, hs) * self.d_omega)
        self.wave_number = self.omega * self.omega / GRAVITY
        cos_chi = math.cos(sea.encounter_angle)
        self.omega_e = self.omega - self.wave_number * sea.speed * cos_chi
        for arr in (self.omega, self.phase, self.amplitude, self.wave_number, self.omega_e):
            arr.flags.writeable = False
        self.calm = hs == 0.0
        self._cos_chi = cos_chi
        # Foil phase offsets psi[i, j] = eps_j - k_j x_i cos(chi), rows [fore, aft].
        # Same operations as _offset, so foil_velocities == orbital_velocity bit for bit.
        self._psi = np.array(
            [self.phase - self.wave_number * (float(x) * cos_chi) for x in (sea.x_fore, sea.x_aft)]
        )
        self._vel_amp = self.amplitude * self.omega * _exp_each(-self.wave_number * sea.foil_depth)
        # [dZ, dM] = G [w_f, w_a], G = ((gzf, gza), (gmf, gma))
        pf, pa = float(sea.phi_fore), float(sea.phi_aft)
        self._gain_floats = ((-a1 * pf, -a1 * pa),
                             (a1 * pf * self.rho_fore, -a1 * pa * self.rho_aft))
        self.moment_scale = float(sea.moment_scale)  # applied to dM after the sum: scale 1 exact
        # the fixed arrays as the kernel reads them (foilsim.kernel.doubles)
        self._kernel_omega_e = doubles(self.omega_e)
        self._kernel_psi = [doubles(row) for row in self._psi]
        self._kernel_vel_amp = doubles(self._vel_amp)

    # -- helpers ---------------------------------------------------------------------------------
    # Scalars go through the same array code as arrays (a 1-element batch), so a value at time t
    # is bit-identical whether t is passed alone or inside an array of any shape or length.
    @staticmethod
    def _times(t) -> tuple[np.ndarray, bool]:
        """(validated times as a float ndarray of at least 1 dimension, t was a scalar)."""
        if isinstance(t, (float, int, np.floating, np.integer)) and not isinstance(t, bool):
            if math.isfinite(t):  # fast path for the common single-time call
                return np.array([float(t)]), True
            tt, scalar = np.array([float(t)]), True
        else:
            tt, scalar = np.asarray(t, dtype=float), False
            if tt.ndim == 0:
                tt, scalar = tt.reshape(1), True
            if tt.size <= 32 and all(map(math.isfinite, tt.ravel().tolist())):
                return tt, scalar  # fast path for the short batches of the plant
        if not np.isfinite(tt).all():
            bad = float(tt[~np.isfinite(tt)].ravel()[0])
            raise ValueError(f"WaveField: time t = {bad!r} s; allowed: finite")
        return tt, scalar

    @staticmethod
    def _position(value, name: str) -> float:
        _real("WaveField", name, value, unit="m")
        return float(value)

    def _offset(self, x: float) -> np.ndarray:
        """The phase offsets eps_j - k_j x cos(chi) of phi_j(t, x) = omega_e,j t + offset_j."""
        return self.phase if x == 0.0 else self.phase - self.wave_number * (x * self._cos_chi)

    def _phase_sum(self, tt: np.ndarray, offset: np.ndarray, amp: np.ndarray,
                   sine: bool) -> np.ndarray:
        """sum_j amp_j trig(omega_e,j t + offset_j) for every t of tt (trig = sin or cos), in
        the kernel (``phase_sums``: j in order); an array of the shape of tt. ``offset`` and
        ``amp``: arrays, or their :func:`foilsim.kernel.doubles` bytes."""
        buffer, out = out_doubles(tt.size)
        KERNEL.phase_sums(doubles(tt), self._kernel_omega_e,
                          offset if type(offset) is bytes else doubles(offset),
                          amp if type(amp) is bytes else doubles(amp), sine, buffer)
        return out.reshape(tt.shape)

    # -- outputs ---------------------------------------------------------------------------------
    @property
    def m0(self) -> float:
        """Zeroth moment of the sampled sea, sum_j A_j^2 / 2 [m^2]; 4 sqrt(m0) ~ Hs."""
        return math.fsum(a * a for a in self.amplitude.tolist()) / 2.0

    def elevation(self, t, x: float = 0.0):
        """Wave elevation eta(t, x) = sum_j A_j cos(omega_e,j t - k_j x cos(chi) + eps_j) [m], UP.

        Parameters
        ----------
        t : float or array_like
            Time [s] (finite).
        x : float
            Point forward of the CG [m], moving with the craft; default 0 (the CG).

        Returns
        -------
        float or ndarray
            A float for scalar ``t``, else an array of the shape of ``t``.
        """
        tt, scalar = self._times(t)
        if not (type(x) is float and x == 0.0):  # the default (the CG) needs no check
            x = self._position(x, "x")
        if self.calm:
            eta = np.zeros(tt.shape)
        else:
            eta = self._phase_sum(tt, self._offset(x), self.amplitude, sine=False)
        return float(eta[0]) if scalar else eta

    def orbital_velocity(self, t, x: float, depth: float | None = None):
        """Vertical orbital velocity w(t) at x forward of the CG and at depth h [m/s], UP.

        w = -sum_j A_j omega_j exp(-k_j h) sin(omega_e,j t - k_j x cos(chi) + eps_j) (docs/model.md
        section 4). Positive UP (water rising); at h = 0 it is d(eta)/dt at a fixed earth point.

        Parameters
        ----------
        t : float or array_like
            Time [s] (finite).
        x : float
            Point forward of the CG [m] (e.g. ``sea.x_fore``).
        depth : float, optional
            Depth h below the mean free surface [m], >= 0; default ``sea.foil_depth``.

        Returns
        -------
        float or ndarray
            A float for scalar ``t``, else an array of the shape of ``t``.
        """
        tt, scalar = self._times(t)
        x = self._position(x, "x")
        if depth is None:
            depth = self.sea.foil_depth
        _real("WaveField", "depth", depth, 0.0, unit="m")
        if self.calm:
            w = np.zeros(tt.shape)
        else:
            amp = self.amplitude * self.omega * _exp_each(-self.wave_number * float(depth))
            w = -self._phase_sum(tt, self._offset(x), amp, sine=True)
        return float(w[0]) if scalar else w

    def foil_velocities(self, t) -> np.ndarray:
        """Orbital velocities [w_fore, w_aft] at the foils, depth ``foil_depth`` [m/s], UP.

        Same formula as :meth:`orbital_velocity` at x = ``x_fore`` and ``x_aft`` (one batch).

        Returns
        -------
        ndarray
            Shape ``np.shape(t) + (2,)``.
        """
        tt, scalar = self._times(t)
        w = self._foil_velocities(tt)
        return w[0] if scalar else w

    def disturbance_grid(self, t0: float, dt: float, start: int, count: int):
        """Wave forcing (dZ, dM) at the grid times t_m = t0 + m dt, m = start .. start + count - 1.

        The sums of :meth:`disturbance`, evaluated with phasor tables instead of one sine per
        component, foil and time (docs/decisions.md, "The wave forcing on the internal grid"):

            dZ(t) = Im sum_j Gz_j exp(i omega_e,j t),
            Gz_j  = -c_j (g_zf exp(i psi_fj) + g_za exp(i psi_aj))

        and alike dM (gains g_mf, g_ma, then times ``moment_scale`` if the sea has one), with
        c_j = A_j omega_j exp(-k_j h) and psi_ij the foil phase offsets. With m = a K + b
        (K = :data:`GRID_TABLE`), exp(i omega_e t_m) = T1[a] T2[b], T1[a] = exp(i omega_e (t0 + a K
        dt)), T2[b] = exp(i omega_e b dt): about count/K cosines and sines per component (and
        the K-row table once per dt) instead of 2 count sines. The kernel (``wave_grid``) forms
        H_j = G_j T1[a]_j per row a and sums Im(H_j T2[b]_j) = Re H_j Im T2 + Im H_j Re T2 over
        j = 0 .. N-1 in order: each value is a function of (t0, dt, m) only, any batch gives the
        same bits.

        It differs from :meth:`disturbance` at t_m by rounding only (both carry the phase
        rounding |omega_e t| eps of their arguments): measured max |difference| / RMS <= 2e-13
        over 100 s at 0.5 ms (tests/unit/test_waves.py).

        Parameters
        ----------
        t0 : float
            Grid origin [s] (finite).
        dt : float
            Grid spacing [s] (finite, > 0).
        start, count : int
            First grid index (>= 0) and number of points (>= 1).

        Returns
        -------
        (dZ, dM)
            Two float arrays of shape (count,) [m/s^2, rad/s^2].
        """
        _real("WaveField.disturbance_grid", "t0", t0, unit="s")
        _real("WaveField.disturbance_grid", "dt", dt, 0.0, lo_open=True, unit="s")
        if isinstance(start, bool) or not isinstance(start, numbers.Integral) or start < 0:
            raise ValueError(f"WaveField.disturbance_grid: start = {start!r}; allowed: int >= 0")
        if isinstance(count, bool) or not isinstance(count, numbers.Integral) or count < 1:
            raise ValueError(f"WaveField.disturbance_grid: count = {count!r}; allowed: int >= 1")
        t0, dt, start, count = float(t0), float(dt), int(start), int(count)
        if self.calm:
            return np.zeros(count), np.zeros(count)
        grid = self.__dict__.get("_grid")
        if grid is None or grid[0] != dt:
            grid = self._grid = self._grid_tables(dt)
        _, table_re, table_im, gains = grid
        (out_dz, dz), (out_dm, dm) = out_doubles(count), out_doubles(count)
        KERNEL.wave_grid(t0, dt, start, count, self._kernel_omega_e, table_re, table_im, gains,
                         out_dz, out_dm)
        scale = getattr(self, "moment_scale", 1.0)
        return dz, (dm if scale == 1.0 else scale * dm)

    def _grid_tables(self, dt: float):
        """(dt, Re T2, Im T2, gains) of :meth:`disturbance_grid`: the table T2[b]_j =
        exp(i omega_e,j b dt) stored [j][b] (b fastest) and the gains [Re Gz, Im Gz, Re Gm,
        Im Gm] (each N), all with ``math.cos``/``math.sin`` and real products; the three
        arrays as the kernel reads them (:func:`foilsim.kernel.doubles`)."""
        k, n = GRID_TABLE, self.omega.size
        args = [(b * dt) * w for w in self.omega_e.tolist() for b in range(k)]
        table_re = np.array([math.cos(a) for a in args]).reshape(n, k)
        table_im = np.array([math.sin(a) for a in args]).reshape(n, k)
        # q_ij = c_j exp(i psi_ij), c_j = A_j omega_j exp(-k_j h): w_i = -Im(P q_i)
        psi = self._psi.tolist()
        c = self._vel_amp
        q_re = [c * np.array([math.cos(v) for v in row]) for row in psi]
        q_im = [c * np.array([math.sin(v) for v in row]) for row in psi]
        (gzf, gza), (gmf, gma) = self._gain_floats
        gains = []
        for g_f, g_a in ((gzf, gza), (gmf, gma)):
            gains += [-(g_f * q_re[0] + g_a * q_re[1]), -(g_f * q_im[0] + g_a * q_im[1])]
        return dt, doubles(table_re), doubles(table_im), doubles(np.concatenate(gains))

    def _foil_velocities(self, tt: np.ndarray) -> np.ndarray:
        if self.calm:
            return np.zeros(tt.shape + (2,))
        w = np.empty(tt.shape + (2,))
        for i in range(2):
            w[..., i] = -self._phase_sum(tt, self._kernel_psi[i], self._kernel_vel_amp,
                                         sine=True)
        return w

    def disturbance(self, t):
        """Wave forcing (dZ [m/s^2], dM [rad/s^2]) of the normalized equations (docs/model.md
        section 4).

        dZ = -a1 (phi_f w_f + phi_a w_a), dM = s_M a1 (phi_f rho_f w_f - phi_a rho_a w_a), with
        w_f, w_a from :meth:`foil_velocities` (positive UP) and s_M = ``SeaState.moment_scale``
        (1 unless a sensitivity asks otherwise). Usable directly as the plant's forcing
        callable (times -> (dZ, dM) of the same shape).

        Parameters
        ----------
        t : float or array_like
            Time [s] (finite).

        Returns
        -------
        (dZ, dM)
            Two floats for scalar ``t``, else two arrays of the shape of ``t``.
        """
        tt, scalar = self._times(t)
        w = self._foil_velocities(tt)
        (gzf, gza), (gmf, gma) = self._gain_floats
        ms = self.moment_scale
        if scalar:  # same IEEE operations as the array branch, on Python floats
            w_f, w_a = w[0].tolist()
            return gzf * w_f + gza * w_a, ms * (gmf * w_f + gma * w_a)
        w_f, w_a = w[..., 0], w[..., 1]
        return gzf * w_f + gza * w_a, ms * (gmf * w_f + gma * w_a)

    def disturbance_rms(self) -> tuple[float, float]:
        """Long-time RMS of (dZ, dM) of this realization, from the components [m/s^2, rad/s^2].

        Component j contributes to dZ (and alike dM) the sinusoid sum_i G_zi c_j
        sin(omega_e,j t + psi_ij), i = fore, aft, c_j = A_j omega_j exp(-k_j h), psi_ij = eps_j -
        k_j x_i cos(chi): its squared amplitude is |sum_i G_zi c_j exp(1j psi_ij)|^2. With distinct
        encounter frequencies the time mean square is half the sum over j; over a finite window
        components with nearly equal omega_e (following seas, where omega_e(omega) folds) still
        beat, so a finite-window RMS scatters around this value.
        """
        c = self._vel_amp
        psi = self._psi.tolist()
        q_re = [c * np.array([math.cos(v) for v in row]) for row in psi]  # fore, aft
        q_im = [c * np.array([math.sin(v) for v in row]) for row in psi]
        rms = []
        for g_f, g_a in self._gain_floats:  # dZ, then dM
            p_re, p_im = g_f * q_re[0] + g_a * q_re[1], g_f * q_im[0] + g_a * q_im[1]
            rms.append(math.sqrt(math.fsum((p_re * p_re + p_im * p_im).tolist()) / 2.0))
        return rms[0], self.moment_scale * rms[1]
