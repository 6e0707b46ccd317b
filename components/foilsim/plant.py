"""Longitudinal dynamics of the fully submerged hydrofoil craft (FSHC): heave and pitch.

Paper: Niu et al. (2025), eqs (7)-(12); coefficients from Liu et al. (2019b), paper Sec. 4.
docs/model.md section 3 gives the normalized form used here.

Axes and signs (docs/model.md section 2): body x forward, z DOWN, theta positive BOW UP, q =
theta_dot, w = body heave velocity (down), U = forward speed. Flaps u = [flap_fore, flap_aft] in
rad, positive flap = more lift (so it accelerates the craft UP, i.e. negative w_dot).

Equations (paper eqs (8)-(9) divided by (Z_wdot - m) and (M_qdot - Iy)):

    w_dot + a3 q_dot = -a1 w - a2 z - a4 q - a5 theta - a6 d_f - a7 d_a + dZ
    b1 w_dot + q_dot = -b2 w - b3 z - b4 q - b5 theta - b6 d_f - b7 d_a + dM

with the 2x2 mass matrix M = [[1, a3], [b1, 1]] (det 1 - a3 b1 = 0.950 nominal). dZ [m/s^2] and
dM [rad/s^2] are the wave forcing terms (see ``foilsim.waves``). Kinematics (paper eq 7):

    z_dot = w cos(theta) - U sin(theta),   theta_dot = q.

State x = [z, theta, w, q]; fixed-step RK4 on an internal grid t = t0 + k h_int (integer k), the
flaps held constant over each call of :meth:`PlantModel.advance` (zero-order hold). These
equations, the RK4, the lumped disturbance and the nominal model are computed by the C kernel
``foilsim._kernel`` (``_kernel.c``, :mod:`foilsim.kernel`), their one implementation: IEEE double
arithmetic in its source's order and the C library's sin/cos (tests/unit/test_plant_native.py
checks it against a plain Python RK4 of the same equations).

State-space form of the paper (eq 10), x1 = [z, theta], x2 = [z_dot, theta_dot]:

    x2_dot = f_bar(x1, x2) + B(x1) u + d_w,

where f_bar and B follow from the NOMINAL coefficients (:func:`nominal_model`); the plant, the
observer and the controllers all call that one function. d_w is the lumped disturbance (waves and
parameter perturbation); :meth:`PlantModel.outputs` evaluates the true d_w = (actual x2_dot) - f_bar
- B u so observer errors can be measured (paper Figs 3-6).

b2 and b7 are missing from the paper: b2 = 0 (trimmed two-foil craft) and b7 = +1.95 1/s^2 (aft flap
lift 4.62 m behind the CG pitches the bow down), both documented in docs/decisions.md.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, fields, replace

import numpy as np

from foilsim.kernel import KERNEL, doubles
from foilsim.pairs import fast_pair

__all__ = [
    "Coefficients",
    "NOMINAL",
    "PlantDiverged",
    "PlantLimits",
    "PlantModel",
    "PlantOutputs",
    "nominal_model",
    "linearize",
    "paper_literal_state_matrix",
    "perturbed_coefficients",
]


@dataclass(frozen=True)
class Coefficients:
    """Normalized hydrodynamic coefficients of the FSHC (paper Sec. 4; docs/model.md section 3).

    Units: a1, a4, b2, b4 [1/s]; a2, a5, a6, a7, b5, b6, b7 [1/s^2]; a3 [m]; b1 [1/m];
    b3 [1/(m s^2)]; speed U [m/s]. Defaults are the paper's values (Liu et al. 2019b) with the two
    coefficients the paper omits: b2 = 0 and b7 = 1.95 (docs/model.md section 3, assumptions).
    """

    speed: float = 22.9
    a1: float = 6.06
    a2: float = 0.338
    a3: float = 3.14
    a4: float = 42.4
    a5: float = 454.0
    a6: float = 51.5
    a7: float = 62.9
    b1: float = 0.016
    b2: float = 0.0
    b3: float = 0.069
    b4: float = 8.45
    b5: float = 0.654
    b6: float = -4.58
    b7: float = 1.95

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"Coefficients.{f.name} = {value!r}: must be finite")
        if not self.speed > 0.0:
            raise ValueError(f"Coefficients.speed = {self.speed!r} m/s: must be > 0")
        det = 1.0 - self.a3 * self.b1
        if abs(det) < 1e-6:
            raise ValueError(
                f"Coefficients: mass matrix singular (1 - a3*b1 = {det:.3g}); a3, b1 out of range"
            )

    @functools.cached_property
    def packed(self) -> bytes:
        """The coefficients as the kernel reads them: doubles in the order of
        ``KERNEL.COEFFICIENTS`` (their names; computed once per object, which is frozen)."""
        return struct.pack(f"={len(KERNEL.COEFFICIENTS)}d",
                           *(float(getattr(self, name)) for name in KERNEL.COEFFICIENTS))


NOMINAL = Coefficients()

# Coefficients subject to the +-10 % model uncertainty of paper Sec. 4.1 (speed is not perturbed).
PERTURBED_FIELDS = tuple(f.name for f in fields(Coefficients) if f.name != "speed")


def perturbed_coefficients(
    nominal: Coefficients, fraction: float, seed: int
) -> Coefficients:
    """Each coefficient multiplied by (1 + fraction * r), r ~ U(-1, 1), from a seeded generator.

    Paper Sec. 4.1: perturbations within +-10 % of nominal (``fraction`` = 0.10). The stream is a
    child of ``SeedSequence(seed)`` (spawn key 1) so it is independent of the wave phases drawn
    from the same seed. ``fraction`` = 0 returns ``nominal`` unchanged.
    """
    if not (math.isfinite(fraction) and 0.0 <= fraction < 1.0):
        raise ValueError(f"perturbation = {fraction!r}: allowed range is [0, 1)")
    if fraction == 0.0:
        return nominal
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(1,)))
    r = rng.uniform(-1.0, 1.0, size=len(PERTURBED_FIELDS))
    values = {
        name: float(getattr(nominal, name) * (1.0 + fraction * ri))
        for name, ri in zip(PERTURBED_FIELDS, r, strict=True)
    }
    return replace(nominal, **values)


def nominal_model(x1, x2, coeffs: Coefficients = NOMINAL) -> tuple[np.ndarray, np.ndarray]:
    """Nominal state-space model x2_dot = f(x1, x2) + B(x1) u (paper eqs 10-12).

    Parameters
    ----------
    x1 : array_like, shape (2,)
        [z (m, down), theta (rad, bow up)].
    x2 : array_like, shape (2,)
        [z_dot (m/s), theta_dot (rad/s)].
    coeffs : Coefficients
        Model coefficients (the observer and controllers use :data:`NOMINAL`).

    Returns
    -------
    f : ndarray, shape (2,)
        Drift [m/s^2, rad/s^2].
    B : ndarray, shape (2, 2)
        Input matrix for u = [flap_fore, flap_aft] (rad) [m/s^2/rad, 1/s^2].

    Notes
    -----
    From the kinematics z_dot = w cos(theta) - U sin(theta): w = (z_dot + U sin theta)/cos theta,
    q = theta_dot and z_ddot = w_dot cos(theta) - q (w sin(theta) + U cos(theta)), with (w_dot,
    q_dot) from eqs 8-9. This is OUR f_bar, derived from the paper's eqs 7-9; it is not the
    paper's literal f_bar of eqs 11-12, which flips the signs of the theta, z_dot and theta_dot
    terms and omits -U q cos(theta) (its linear form has eigenvalues +7.36 +- 2.54j and
    contradicts eqs 7-9; docs/model.md section 3).
    """
    f0, f1, b00, b01, b10, b11 = _nominal_terms(
        coeffs, _flap_accelerations(coeffs),
        float(x1[0]), float(x1[1]), float(x2[0]), float(x2[1]),
    )
    return np.array([f0, f1]), np.array([[b00, b01], [b10, b11]])


def _nominal_terms(coeffs: Coefficients, flap_acc, z: float, theta: float, z_dot: float,
                   q: float) -> tuple[float, float, float, float, float, float]:
    """:func:`nominal_model` on Python floats: (f0, f1, B00, B01, B10, B11).

    The one implementation of f_bar and B (the kernel's ``nominal_terms``; ``nominal_model``
    wraps it in arrays); ``flap_acc`` is ``_flap_accelerations(coeffs)``, which per-step callers
    look up once (hashing the coefficients at every call costs more than the model itself).

    Raises
    ------
    ValueError
        If ``theta`` is infinite.
    """
    (b00, b01), (b10, b11) = flap_acc
    return _KERNEL_NOMINAL(coeffs.packed, b00, b01, b10, b11, z, theta, z_dot, q)


_KERNEL_NOMINAL = KERNEL.nominal_terms
_KERNEL_ADVANCE = KERNEL.advance
_KERNEL_OUTPUTS = KERNEL.outputs


@functools.lru_cache(maxsize=64)
def _flap_accelerations(coeffs: Coefficients) -> tuple[tuple[float, float], tuple[float, float]]:
    """M^-1 [[-a6, -a7], [-b6, -b7]]: body accelerations (w_dot, q_dot) per rad of flap,
    M^-1 = [[1, -a3], [-b1, 1]] / (1 - a3 b1) written out on floats."""
    c = coeffs
    det = 1.0 - c.a3 * c.b1
    return (((-c.a6 + c.a3 * c.b6) / det, (-c.a7 + c.a3 * c.b7) / det),
            ((c.b1 * c.a6 - c.b6) / det, (c.b1 * c.a7 - c.b7) / det))


def linearize(coeffs: Coefficients = NOMINAL) -> tuple[np.ndarray, np.ndarray]:
    """Linearization at the trim x = 0, u = 0: x_dot = A x + B u, x = [z, theta, w, q].

    With b2 = 0 the nominal A has eigenvalues about -9.86, -4.31, -1.22, +0.825 1/s (docs/model.md
    section 3): the heave/depth mode diverges, so the open-loop plant is unstable.
    Plain float arithmetic: rows 3-4 are M^-1 K with M^-1 = [[1, -a3], [-b1, 1]] / (1 - a3 b1)
    written out (the form of :func:`_flap_accelerations`, which gives B).
    """
    c = coeffs
    det = 1.0 - c.a3 * c.b1
    kz = (-c.a2, -c.a5, -c.a1, -c.a4)
    km = (-c.b3, -c.b5, -c.b2, -c.b4)
    a = np.array([
        [0.0, -c.speed, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [(kz[j] - c.a3 * km[j]) / det for j in range(4)],
        [(km[j] - c.b1 * kz[j]) / det for j in range(4)],
    ])
    b = np.array([[0.0, 0.0], [0.0, 0.0], *_flap_accelerations(coeffs)])
    return a, b


def paper_literal_state_matrix(coeffs: Coefficients = NOMINAL) -> np.ndarray:
    """The paper's eqs 10-12 taken literally, linearised at trim: x_dot = A x, x = [z, theta,
    z_dot, theta_dot] (for the record only; the model never uses it, docs/model.md section 3).

    Eq 11 gives z_ddot = ((a3 b3 - a2) z - (a3 b5 - a5) theta - (a3 b2 - a1) z_dot / cos(theta)
    - (a3 b4 - a4) theta_dot)/det + ((a3 b2 - a1)/det) U tan(theta) (eq 12), and alike for
    theta_ddot with (a2 b1 - b3), (a5 b1 - b5), (a1 b1 - b2), (a4 b1 - b4), det = 1 - a3 b1.
    Against eqs 7-9 (:func:`linearize`) the theta, z_dot and theta_dot terms have the wrong sign
    and z_ddot lacks -U q cos(theta) (from z_dot = w cos(theta) - U sin(theta)). Nominal
    eigenvalues: +7.36 +- 2.54j and -0.08 +- 0.61j 1/s, an oscillatory divergence no hydrofoil
    has (ours: -9.86, -4.31, -1.22, +0.825 1/s).
    """
    c = coeffs
    det = 1.0 - c.a3 * c.b1
    u = c.speed
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2] = [(c.a3 * c.b3 - c.a2) / det,
            -(c.a3 * c.b5 - c.a5) / det + (c.a3 * c.b2 - c.a1) / det * u,
            -(c.a3 * c.b2 - c.a1) / det, -(c.a3 * c.b4 - c.a4) / det]
    a[3] = [(c.a2 * c.b1 - c.b3) / det,
            -(c.a5 * c.b1 - c.b5) / det + (c.a1 * c.b1 - c.b2) / det * u,
            -(c.a1 * c.b1 - c.b2) / det, -(c.a4 * c.b1 - c.b4) / det]
    return a


@dataclass(frozen=True)
class PlantLimits:
    """Physical envelope; leaving it stops the simulation with :class:`PlantDiverged`.

    foil_depth [m]: foils broach (leave the water) when z < -foil_depth (z is down).
    max_pitch [rad]: |theta| beyond it is outside the small-angle model (default 30 deg).
    max_heave [m]: |z| beyond it is hull-borne / outside the model (default 10 m).
    """

    foil_depth: float = 2.5
    max_pitch: float = math.radians(30.0)
    max_heave: float = 10.0


def _check_kernel_layout() -> None:
    """The kernel's parameter names are the fields it is packed from (by name): the
    :class:`Coefficients` fields, and ``step`` with the :class:`PlantLimits` fields."""
    for what, names, want in (
        ("COEFFICIENTS", KERNEL.COEFFICIENTS, [f.name for f in fields(Coefficients)]),
        ("SETTINGS", KERNEL.SETTINGS, ["step"] + [f.name for f in fields(PlantLimits)]),
    ):
        if sorted(names) != sorted(want):
            raise ImportError(
                f"foilsim.plant: the kernel's {what} {names} are not the fields {tuple(want)}: "
                "rebuild it (`make venv`)"
            )


_check_kernel_layout()


def _packed_settings(limits: PlantLimits, step: float) -> bytes:
    """The RK4 step [s] and the envelope as the kernel reads them (``KERNEL.SETTINGS``)."""
    values = {"step": step, **{f.name: getattr(limits, f.name) for f in fields(limits)}}
    return struct.pack(f"={len(KERNEL.SETTINGS)}d",
                       *(float(values[name]) for name in KERNEL.SETTINGS))


class PlantDiverged(RuntimeError):
    """The state left the physical envelope (foils out of the water, pitch beyond the model)."""


@dataclass(frozen=True)
class PlantOutputs:
    """Outputs at a communication point (SI units, docs/model.md section 2)."""

    z: float
    theta: float
    z_dot: float
    theta_dot: float
    w: float
    q: float
    dist_z: float
    dist_theta: float
    wave_elevation: float
    z_ddot: float
    """True vertical acceleration d2z/dt2 of the CG [m/s^2], positive down (earth frame)."""


FORCING_BLOCK = 801
"""Half steps of wave forcing evaluated per call of the forcing [-] (80 macro steps of 5 RK4
steps): large enough that the per-call overhead of the grid sums is small against their work
(``bench/hot_path.py --forcing`` prints the cost per block size), small enough that the work
past the end of a run (at most one block) does not matter."""

ELEVATION_BLOCK = 20
"""Communication points of wave elevation evaluated per call of the elevation [-]."""

Forcing = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""Wave forcing: times (s, array) -> (dZ [m/s^2], dM [rad/s^2]) arrays of the same shape.

A pure function of time whose value at a time does not depend on the other times of the batch
(as ``foilsim.waves.WaveField.disturbance``): the plant evaluates it in blocks of
:data:`FORCING_BLOCK` half-step times of its internal grid and takes every RK stage value and
the value of :meth:`PlantModel.outputs` from the block."""

GridForcing = Callable[[float, float, int, int], tuple[np.ndarray, np.ndarray]]
"""Wave forcing on a uniform grid: (t0, dt, start, count) -> (dZ, dM) arrays of length count at
the times t0 + m dt, m = start .. start + count - 1; each value a function of (t0, dt, m) only,
whatever the batch (as ``foilsim.waves.WaveField.disturbance_grid``)."""


class PlantModel:
    """Perturbed FSHC plant integrated with fixed-step RK4 (docs/model.md section 3).

    Parameters
    ----------
    coeffs : Coefficients
        TRUE (possibly perturbed) coefficients used to integrate.
    forcing : callable or None
        Wave forcing times -> (dZ, dM), a pure function of time (:data:`Forcing`); None = calm
        water.
    elevation : callable or None
        times -> wave elevation at the CG (m), for output only.
    forcing_grid : callable or None
        The same forcing on a uniform grid, (t0, dt, start, count) -> (dZ, dM) at t0 + m dt,
        m = start .. start + count - 1 (:data:`GridForcing`, e.g.
        ``foilsim.waves.WaveField.disturbance_grid``). When given, the plant takes every
        forcing value from it (on its half-step grid t0 + m h/2) instead of ``forcing``.
    internal_step : float
        RK4 step h_int [s] (default 1 ms, docs/model.md section 8).
    x0 : sequence of 4 floats
        Initial [z (m), theta (rad), w (m/s), q (rad/s)].
    start_time : float
        t0 [s]; internal time is t0 + k h_int.
    limits : PlantLimits
        Envelope checked after every internal step.
    nominal : Coefficients
        Nominal model used to define the lumped disturbance output.
    """

    def __init__(
        self,
        coeffs: Coefficients = NOMINAL,
        forcing: Forcing | None = None,
        elevation: Callable[[np.ndarray], np.ndarray] | None = None,
        internal_step: float = 1e-3,
        x0=(0.0, 0.0, 0.0, 0.0),
        start_time: float = 0.0,
        limits: PlantLimits = PlantLimits(),
        nominal: Coefficients = NOMINAL,
        forcing_grid: GridForcing | None = None,
    ):
        if not (math.isfinite(internal_step) and internal_step > 0.0):
            raise ValueError(f"internal_step = {internal_step!r} s: must be finite and > 0")
        x0 = [float(v) for v in x0]
        if len(x0) != 4 or not all(math.isfinite(v) for v in x0):
            raise ValueError(f"x0 = {x0!r}: need 4 finite values [z, theta, w, q]")
        self.coeffs = coeffs
        self.nominal = nominal
        self.forcing = forcing
        self.forcing_grid = forcing_grid
        self.elevation = elevation
        self.h = float(internal_step)
        self.t0 = float(start_time)
        self.limits = limits
        self.x0 = tuple(x0)
        # Caches of pure functions of time on the internal grid (never part of the state):
        # forcing block (first half-step index, forcing, dZ array, dM array) and elevation block
        # (first step index, stride, elevation, values); see _forcing_arrays / _elevation_at.
        self._fblock = None
        self._eblock = None
        self._n_sub_last = 0
        self._flap_key = self._flap = None  # nominal coefficients -> their flap matrix, flat
        self._zeros = b""  # calm water's forcing, as the kernel reads it
        self._settings = (None, None, b"")  # (limits, h, kernel settings)
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to x0 at t0 (k = 0)."""
        self.x = list(self.x0)
        self.k = 0

    @property
    def time(self) -> float:
        """Current internal time t0 + k h_int [s]."""
        return self.t0 + self.k * self.h

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable, bit-exact)."""
        return {"x": [float(v) for v in self.x], "k": int(self.k)}

    def set_state(self, state: dict) -> None:
        x = [float(v) for v in state["x"]]
        if len(x) != 4 or not all(math.isfinite(v) for v in x):
            raise ValueError(f"PlantModel.set_state: x = {x!r}; allowed: 4 finite values")
        self.x = x
        self.k = int(state["k"])

    # -- dynamics --------------------------------------------------------------------------------
    def _forcing_arrays(self, m: int, count: int) -> tuple[bytes, bytes, int]:
        """Forcing at the half-step times t0 + (m + j) h/2, j = 0 .. count - 1.

        Returns (dZ, dM, offset), the arrays as the kernel reads them (float64 bytes,
        :func:`foilsim.kernel.doubles`): the values for j are at index offset + j. They
        come from a block of :data:`FORCING_BLOCK` half steps evaluated in one call and cached,
        keyed by half-step index: of ``forcing_grid`` when given, else of ``forcing`` at the
        times t0 + (integer index) * (h/2). Both are pure functions of time (of the grid index)
        whose values do not depend on the batch, so any block gives the same bits.
        """
        grid = self.forcing_grid
        forcing = self.forcing if grid is None else grid
        if forcing is None:
            zeros = self._zeros
            if len(zeros) < 8 * count:
                zeros = self._zeros = bytes(8 * count)
            return zeros, zeros, 0
        blk = self._fblock
        if blk is not None and blk[1] is forcing:
            start = blk[0]
            if start <= m and m + count <= start + blk[4]:
                return blk[2], blk[3], m - start
        blk = self._new_block(forcing, grid, m, count)
        return blk[2], blk[3], 0

    def _new_block(self, forcing, grid, m: int, count: int) -> tuple:
        """Evaluate and cache the forcing block from half step m: (m, forcing, dZ, dM, number
        of values), dZ and dM as the kernel reads them (:func:`foilsim.kernel.doubles`)."""
        n = max(count, FORCING_BLOCK)
        if grid is not None:
            dz, dm = grid(self.t0, 0.5 * self.h, m, n)
        else:
            dz, dm = forcing(self.t0 + (m + np.arange(n)) * (0.5 * self.h))
        dz, dm = doubles(dz), doubles(dm)
        blk = self._fblock = (m, forcing, dz, dm, min(len(dz), len(dm)) // 8)
        return blk

    def _elevation_at(self, k: int) -> float:
        """Wave elevation at the grid time t0 + k h (0 without an elevation callable).

        Evaluated in blocks of :data:`ELEVATION_BLOCK` communication points ahead (stride = the
        n_sub of the last :meth:`advance`), cached; the same pure-function argument as
        :meth:`_forcing_arrays`. Before any advance, a single point.
        """
        elevation = self.elevation
        if elevation is None:
            return 0.0
        blk = self._eblock
        if blk is not None and blk[2] is elevation:
            d, stride, values = k - blk[0], blk[1], blk[3]
            if d >= 0 and d % stride == 0 and d // stride < len(values):
                return values[d // stride]
        stride = self._n_sub_last
        if stride < 1:
            return float(np.asarray(elevation(np.array([self.t0 + k * self.h])))[0])
        times = self.t0 + (k + stride * np.arange(ELEVATION_BLOCK)) * self.h
        values = np.asarray(elevation(times), dtype=float).tolist()
        self._eblock = (k, stride, elevation, values)
        return values[0]

    def advance(self, u, n_sub: int) -> None:
        """Integrate n_sub internal RK4 steps with flaps u = [fore, aft] (rad) held.

        The kernel's ``advance``: x_{k+1} = x_k + h/6 (k1 + 2 k2 + 2 k3 + k4), the stages at
        t_k, t_k + h/2 (twice) and t_k + h with the forcing of :meth:`_forcing_arrays`.

        Raises
        ------
        PlantDiverged
            When the state leaves :class:`PlantLimits` (the state is left at the last valid step).
        """
        pair = fast_pair(u)
        d_f, d_a = (float(u[0]), float(u[1])) if pair is None else pair
        k = self.k
        dz, dm, off = self._forcing_arrays(2 * k, 2 * n_sub + 1)
        limits, h, settings = self._settings
        if limits is not self.limits or h is not self.h:
            settings = _packed_settings(self.limits, self.h)
            self._settings = (self.limits, self.h, settings)
        x = _KERNEL_ADVANCE(self.x, d_f, d_a, n_sub, self.coeffs.packed, settings, dz, dm, off)
        if type(x) is not list:  # (steps done, last valid state, the state that left)
            done, valid, bad = x
            self.x, self.k = valid, k + done
            raise self._diverged(bad, self.t0 + (k + done + 1) * self.h)
        self.x = x
        self.k = k + n_sub
        self._n_sub_last = n_sub

    def _diverged(self, x, t) -> PlantDiverged:
        """The error for the state x at time t outside :class:`PlantLimits`."""
        z, theta = x[0], x[1]
        lim = self.limits
        if not all(math.isfinite(v) for v in x):
            return PlantDiverged(f"state became non-finite at t = {t:.6g} s: {x}")
        if z < -lim.foil_depth:
            return PlantDiverged(
                f"foils left the water at t = {t:.6g} s: z = {z:.4g} m < -foil_depth = "
                f"{-lim.foil_depth:.4g} m"
            )
        if abs(z) > lim.max_heave:
            return PlantDiverged(
                f"heave z = {z:.4g} m beyond +-{lim.max_heave:.4g} m at t = {t:.6g} s"
            )
        return PlantDiverged(
            f"pitch theta = {math.degrees(theta):.4g} deg beyond +-"
            f"{math.degrees(lim.max_pitch):.4g} deg at t = {t:.6g} s"
        )

    def outputs(self, u) -> PlantOutputs:
        """Outputs at the current time with flaps u applied (for the lumped disturbance).

        dist = (actual x2_dot with true coefficients and waves) - f_bar - B u (nominal).
        """
        z, theta, z_dot, q, w, dist_z, dist_theta, eta, z_ddot = self.output_values(u)
        return PlantOutputs(z=z, theta=theta, z_dot=z_dot, theta_dot=q, w=w, q=q,
                            dist_z=dist_z, dist_theta=dist_theta, wave_elevation=eta,
                            z_ddot=z_ddot)

    def output_values(self, u) -> tuple:
        """:meth:`outputs` as Python floats (z, theta, z_dot, theta_dot, w, dist_z, dist_theta,
        wave_elevation, z_ddot) (theta_dot = q).

        The kernel's ``outputs``: z_dot = w cos(theta) - U sin(theta), the true vertical
        acceleration z_ddot = w_dot cos(theta) - q (w sin(theta) + U cos(theta)) [m/s^2, down
        positive] (the time derivative of z_dot, eq 11's first row with the true coefficients),
        and d_w = (z_ddot, q_dot) with the true coefficients and the forcing at t0 + k h
        (half-step index 2k), minus f_bar and B u of the nominal model
        (:func:`_nominal_terms`), B u = B [d_f, d_a].
        """
        x = self.x
        k = self.k
        pair = fast_pair(u)
        d_f, d_a = (float(u[0]), float(u[1])) if pair is None else pair
        nominal = self.nominal
        if nominal is not self._flap_key:
            (b00, b01), (b10, b11) = _flap_accelerations(nominal)
            self._flap_key, self._flap = nominal, (b00, b01, b10, b11)
        b00, b01, b10, b11 = self._flap
        dz, dm, off = self._forcing_arrays(2 * k, 1)
        z_dot, z_ddot, dist_z, dist_theta = _KERNEL_OUTPUTS(
            x, d_f, d_a, self.coeffs.packed, nominal.packed, b00, b01, b10, b11, dz, dm, off)
        z, theta, w, q = x
        return z, theta, z_dot, q, w, dist_z, dist_theta, self._elevation_at(k), z_ddot


def craft_in_sea(
    sea,
    geometry: Coefficients = NOMINAL,
    perturbation: float = 0.0,
    internal_step: float = 1e-3,
    z0: float = 0.0,
    theta0: float = 0.0,
    start_time: float = 0.0,
    limits: PlantLimits = PlantLimits(),
) -> PlantModel:
    """The perturbed craft in the irregular sea ``sea`` (a ``foilsim.waves.SeaState``).

    The one construction used by the HydrofoilPlant FMU and the in-process loop: true
    coefficients = ``geometry`` perturbed from ``sea.seed`` (paper Sec. 4.1), wave forcing with
    the lever factors of ``geometry`` (calm water when Hs = 0), evaluated on the internal grid
    by ``WaveField.disturbance_grid`` (phasor tables, docs/decisions.md), initial state [z0,
    theta0, U tan(theta0), 0] so that z_dot(0) = 0, lumped disturbance defined against
    :data:`NOMINAL` (the model of the observer and controllers).
    """
    from foilsim.waves import WaveField

    if sea.speed != geometry.speed:
        raise ValueError(
            f"craft_in_sea: sea speed {sea.speed!r} m/s differs from the craft's speed "
            f"{geometry.speed!r} m/s"
        )
    waves = WaveField(sea, geometry) if sea.significant_wave_height > 0.0 else None
    return PlantModel(
        coeffs=perturbed_coefficients(geometry, perturbation, sea.seed),
        forcing=None if waves is None else waves.disturbance,
        forcing_grid=None if waves is None else waves.disturbance_grid,
        elevation=None if waves is None else waves.elevation,
        internal_step=internal_step,
        x0=(z0, theta0, geometry.speed * math.tan(theta0), 0.0),
        start_time=start_time,
        limits=limits,
        nominal=NOMINAL,
    )
