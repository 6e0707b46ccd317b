"""LQR baseline: linear state feedback with integral action on heave, on the nominal linear model.

A reference row for the sliding-mode controllers (the paper compares no linear baseline). The
design model is the plant's linearization at trim (``foilsim.plant.linearize``, docs/model.md
section 3) in the measured coordinates xi = [z, theta, z_dot, theta_dot] (the estimator's form,
:func:`foilsim.estimator.linear_model`):

    xi_dot = A xi + B u,    u = [flap_fore, flap_aft] [rad],

sampled with the flaps held over the macro step h (zero-order hold, [F G; 0 I] = expm([A B; 0
0] h), :func:`foilsim.estimator.expm`), and augmented with the integral of the heave error
(forward Euler, exactly what the law below does):

    e = xi - xi_d,   x_I,{n+1} = x_I,n + h e_z,n,   s = [e, x_I]  (5 states).

Gains by Bryson's rule (docs/decisions.md, "LQR baseline"), per sample

    J = sum_n s_n' Q s_n + u_n' R u_n,
    Q = diag(1/e_z^2, 1/e_theta^2, 0, 0, 1/(e_z T)^2),   R = diag(1/u_max^2, 1/u_max^2),

e_z, e_theta the largest acceptable heave and pitch errors, T the time over which an error
e_z may persist (so e_z T is the largest acceptable heave-error integral), u_max the flap
limit. K = (R + G' P G)^-1 G' P F with P the stabilizing solution of the discrete algebraic
Riccati equation P = F' P F - F' P G (R + G' P G)^-1 G' P F + Q, computed once per design
(:func:`design`, cached) by the structure-preserving doubling algorithm (:func:`solve_dare`).

Control law, per sample (no computational delay: the command of the sample acts over the next
step, as in the design model):

    u_ff = B2^-1 (x_d_ddot - A2 xi_d)           (A2, B2: the z_ddot, theta_ddot rows of A, B)
    u    = clip(u_ff - K [e; x_I], -u_max, u_max),    then x_I <- x_I + h e_z,

xi_d = [z_ref, theta_ref, z_ref_dot, theta_ref_dot]: the nominal feed-forward that holds the
linear model on the reference; the integrator removes the steady heave error the +-10 %
coefficient perturbation leaves (docs/decisions.md). Information set: the states and the
references with their derivatives, as TSMC (the paper's baseline without disturbance
compensation): no observer estimate, no anti-windup input. The command is limited to the flap
bound of the design, u_max (an unbounded linear command is no flap angle; with the ideal servo
at the same limit the flaps are unchanged). Outputs: the commands [rad] and, in
the slots of the sliding variables, s_z = x_I [m s] and s_theta = 0.

Reproducibility: the design (expm, the doubling iteration, the 2x2 and 5x5 inverses) and the
law are plain Python float expressions or numpy ELEMENTWISE operations in an order fixed here;
no BLAS or LAPACK call reaches a gain or a command (scipy.linalg.solve_discrete_are is the tests'
oracle). Units SI, rad; signs as the plant (docs/model.md section 2): z positive DOWN, theta
BOW UP, flaps positive = more lift.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from foilsim.declarations import parameter
from foilsim.estimator import expm, linear_model
from foilsim.pairs import checked_pair, float_pairs
from foilsim.plant import NOMINAL, Coefficients

__all__ = ["Lqr", "LqrDesign", "LqrGains", "design", "solve_dare"]

COMPONENT = "Lqr"
STATE_VERSION = 1
MAX_DOUBLING = 60
"""Cap on the doubling iterations (quadratic convergence: about 10-20 are needed)."""
DARE_TOLERANCE = 1e-14
"""Relative change of P between two doubling iterations at convergence."""
_DEG = math.pi / 180.0
_RULE = "docs/decisions.md, 'LQR baseline' (Bryson's rule)"


@dataclass(frozen=True)
class LqrGains:
    """The Bryson maxima of the LQR design (module docstring; sources in docs/decisions.md).

    Attributes
    ----------
    max_error : (float, float)
        Largest acceptable heave [m] and pitch [rad] error. Default (0.076 m, 0.935 deg): the
        largest heave RMSE of paper Table 3 and pitch RMSE of paper Table 5 (both TSMC at 60
        deg), the errors of the paper's worst controller in the same sea (the robustness map's
        "stops working" threshold, docs/decisions.md).
    settle_time : float
        T [s]: the largest acceptable heave-error integral is max_error_z * T. Default 3.3 s,
        the paper's longest tracking convergence time (Sec. 4.2, TSMC case 2).
    max_flap : float
        u_max [rad], both flaps. Default 45 deg, the flap limit (paper Sec. 4.1).
    integral : bool
        Integral action on heave (default true); false: plain state feedback (4 states).
    """

    max_error: tuple = parameter((0.076, 0.935 * _DEG), ("m", "rad"), (1e-6, 10.0),
                                 "largest acceptable error (Bryson's rule)",
                                 "paper Tables 3 and 5, largest RMSE (TSMC, 60 deg); " + _RULE)
    settle_time: float = parameter(3.3, "s", (1e-3, 1e3), "T: largest acceptable heave-error "
                                   "integral = max_error_z * T (Bryson's rule)",
                                   "paper Sec. 4.2, longest convergence time; " + _RULE)
    max_flap: float = parameter(45.0 * _DEG, "rad", (1e-4, math.pi / 2), "largest acceptable "
                                "flap angle (Bryson's rule)", "paper Sec. 4.1 (+-45 deg); " + _RULE)
    integral: bool = parameter(True, "1", None, "integral action on heave (true) or plain "
                               "state feedback (false)", _RULE)

    def __post_init__(self):
        o = "LqrGains"
        for name, lo, hi in (("settle_time", 1e-3, 1e3), ("max_flap", 1e-4, math.pi / 2)):
            v = getattr(self, name)
            if not _real(v) or not lo <= v <= hi:
                raise ValueError(f"{o}.{name} = {v!r}: allowed range is [{lo:g}, {hi:g}]")
        try:
            ez, eth = self.max_error
        except (TypeError, ValueError):
            raise ValueError(f"{o}.max_error = {self.max_error!r}: need (heave [m], pitch "
                             "[rad])") from None
        for label, v in (("max_error_z", ez), ("max_error_theta", eth)):
            if not _real(v) or not 1e-6 <= v <= 10.0:
                raise ValueError(f"{o}.{label} = {v!r}: allowed range is [1e-06, 10]")
        if not isinstance(self.integral, (bool, np.bool_)):
            raise ValueError(f"{o}.integral = {self.integral!r}: must be true or false")

    def weights(self) -> tuple[tuple[float, ...], tuple[float, float]]:
        """(diag Q, diag R) of the module docstring (Q of length 5, or 4 without integral)."""
        ez, eth = (float(v) for v in self.max_error)
        q = (1.0 / (ez * ez), 1.0 / (eth * eth), 0.0, 0.0)
        if self.integral:
            ei = ez * float(self.settle_time)
            q += (1.0 / (ei * ei),)
        r = 1.0 / (float(self.max_flap) * float(self.max_flap))
        return q, (r, r)


def _real(v) -> bool:
    return (not isinstance(v, bool) and isinstance(v, (int, float, np.floating, np.integer))
            and math.isfinite(v))


# ---------------------------------------------------------------------------------------------
# fixed-order linear algebra on lists of rows (design time only)
# ---------------------------------------------------------------------------------------------
def _mm(a: list, b: list) -> list:
    """a b, each entry summed over j = 0, 1, ... in this order."""
    cols = len(b[0])
    out = []
    for row in a:
        line = []
        for c in range(cols):
            s = row[0] * b[0][c]
            for j in range(1, len(b)):
                s = s + row[j] * b[j][c]
            line.append(s)
        out.append(line)
    return out


def _t(a: list) -> list:
    return [list(col) for col in zip(*a, strict=True)]


def _add(a: list, b: list) -> list:
    return [[x + y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)]


def _eye(n: int) -> list:
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def _inv(a: list) -> list:
    """a^-1 by Gauss-Jordan elimination with partial pivoting (ValueError if singular)."""
    n = len(a)
    m = [list(row) + e for row, e in zip(a, _eye(n), strict=True)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        if m[p][c] == 0.0:
            raise ValueError(f"{COMPONENT}: singular matrix in the Riccati design")
        m[c], m[p] = m[p], m[c]
        piv = m[c][c]
        m[c] = [v / piv for v in m[c]]
        for r in range(n):
            if r != c and m[r][c] != 0.0:
                f = m[r][c]
                m[r] = [v - f * w for v, w in zip(m[r], m[c], strict=True)]
    return [row[n:] for row in m]


def _sym(a: list) -> list:
    n = len(a)
    return [[(a[i][j] + a[j][i]) * 0.5 for j in range(n)] for i in range(n)]


def solve_dare(f: list, g: list, q: list, r: list) -> list:
    """Stabilizing P of P = F'PF - F'PG (R + G'PG)^-1 G'PF + Q (structure-preserving doubling).

    A_0 = F, G_0 = G R^-1 G', H_0 = Q; with W = I + G_k H_k,
    A_{k+1} = A_k W^-1 A_k,  G_{k+1} = G_k + A_k W^-1 G_k A_k',  H_{k+1} = H_k + A_k' H_k W^-1 A_k;
    H_k -> P quadratically when (F, G) is stabilizable and (F, Q^1/2) detectable (Chu, Fan, Lin,
    Wang, "Structure-preserving algorithms for periodic discrete-time algebraic Riccati
    equations", Int. J. Control 77 (2004)). Lists of rows in, list of rows out; ValueError if
    not converged within MAX_DOUBLING iterations."""
    n = len(f)
    a_k, h_k = [list(row) for row in f], _sym(q)
    g_k = _sym(_mm(_mm(g, _inv(r)), _t(g)))
    for _ in range(MAX_DOUBLING):
        w_inv = _inv(_add(_eye(n), _mm(g_k, h_k)))
        wa = _mm(w_inv, a_k)
        h_new = _sym(_add(h_k, _mm(_mm(_t(a_k), h_k), wa)))
        g_k = _sym(_add(g_k, _mm(_mm(a_k, _mm(w_inv, g_k)), _t(a_k))))
        a_k = _mm(a_k, wa)
        scale = max(abs(v) for row in h_new for v in row)
        change = max(abs(x - y) for rn, ro in zip(h_new, h_k, strict=True)
                     for x, y in zip(rn, ro, strict=True))
        h_k = h_new
        if not math.isfinite(scale):
            break
        if change <= DARE_TOLERANCE * scale:
            return h_k
    raise ValueError(f"{COMPONENT}: the Riccati doubling iteration did not converge in "
                     f"{MAX_DOUBLING} iterations (check max_error, max_flap, settle_time)")


# ---------------------------------------------------------------------------------------------
# design
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LqrDesign:
    """The design of one (gains, step, coefficients): the sampled augmented model (F, G), the
    weights, P, the gain K (2 x 5 or 2 x 4) and the feed-forward matrix C (2 x 6) with u_ff =
    C [z_ref, theta_ref, z_ref_dot, theta_ref_dot, z_ref_ddot, theta_ref_ddot]. Lists of rows."""

    f: tuple
    g: tuple
    q: tuple
    r: tuple
    p: tuple
    k: tuple
    feedforward: tuple


def _sampled(a: np.ndarray, b: np.ndarray, h: float, integral: bool) -> tuple[list, list]:
    m = np.zeros((6, 6))
    m[:4, :4] = a
    m[:4, 4:] = b
    e = expm(m * h).tolist()
    f = [row[:4] for row in e[:4]]
    g = [row[4:] for row in e[:4]]
    if integral:  # x_I <- x_I + h e_z
        f = [row + [0.0] for row in f] + [[h, 0.0, 0.0, 0.0, 1.0]]
        g = g + [[0.0, 0.0]]
    return f, g


@functools.lru_cache(maxsize=16)
def design(gains: LqrGains, step: float, coeffs: Coefficients = NOMINAL) -> LqrDesign:
    """The LQR design of the module docstring (a pure function of immutable arguments, cached:
    every run of a study builds the same controller)."""
    a, b = linear_model(coeffs)
    f, g = _sampled(a, b, float(step), bool(gains.integral))
    qd, rd = gains.weights()
    n = len(f)
    q = [[qd[i] if i == j else 0.0 for j in range(n)] for i in range(n)]
    r = [[rd[0], 0.0], [0.0, rd[1]]]
    p = solve_dare(f, g, q, r)
    gtp = _mm(_t(g), p)
    k = _mm(_inv(_add(r, _mm(gtp, g))), _mm(gtp, f))
    a2, b2 = a.tolist()[2:], b.tolist()[2:]
    ff = _mm(_inv(b2), [[-v for v in row] + [1.0 if j == i else 0.0 for j in range(2)]
                        for i, row in enumerate(a2)])
    rows = lambda m: tuple(tuple(float(v) for v in row) for row in m)  # noqa: E731
    return LqrDesign(rows(f), rows(g), rows(q), rows(r), rows(p), rows(k), rows(ff))


# ---------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------
class Lqr:
    """The LQR baseline of the module docstring, one :meth:`step_values` call per sample.

    Parameters
    ----------
    lqr : LqrGains
        The Bryson maxima (defaults: docs/decisions.md, "LQR baseline").
    step : float
        Sample period h [s] (the macro step), finite and > 0.
    memory : str
        Unused (no fractional operator); accepted for the controllers' uniform signature.
    coefficients : Coefficients
        The design model's coefficients (default the nominal ones).
    """

    kind = "lqr"
    excess_source = "servo"
    """The excess input is not used (no anti-windup); named for the loop's uniform interface."""

    def __init__(self, lqr: LqrGains = LqrGains(), step: float = 5e-3, memory: str = "bounded",
                 coefficients: Coefficients = NOMINAL):
        if not isinstance(lqr, LqrGains):
            raise ValueError(f"{COMPONENT}: lqr must be LqrGains, got {lqr!r}")
        if not (_real(step) and step > 0):
            raise ValueError(f"{COMPONENT}: step = {step!r} s: must be finite and > 0")
        if memory not in ("bounded", "full"):
            raise ValueError(f"{COMPONENT}: memory = {memory!r}: allowed values are "
                             "('bounded', 'full')")
        if not isinstance(coefficients, Coefficients):
            raise ValueError(f"{COMPONENT}: coefficients must be Coefficients, got "
                             f"{coefficients!r}")
        self.gains, self.h = lqr, float(step)
        self.design = design(lqr, self.h, coefficients)
        k = self.design.k
        self._k = tuple(tuple(row) + (0.0,) * (5 - len(row)) for row in k)
        self._ff = self.design.feedforward
        self._integral = bool(lqr.integral)
        self._limit = float(lqr.max_flap)
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first sample (x_I = 0)."""
        self._n = 0
        self._xi = 0.0

    @property
    def integral_state(self) -> float:
        """x_I, the integral of the heave error [m s]."""
        return self._xi

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable, floats round-trip exactly)."""
        return {"format": "foilsim.lqr.Lqr", "version": STATE_VERSION, "n": self._n,
                "x_int": self._xi}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly (validated whole first)."""
        if not isinstance(state, dict) or state.get("format") != "foilsim.lqr.Lqr" or state.get(
                "version") != STATE_VERSION:
            raise ValueError(f"{COMPONENT}.set_state: state {state!r}: expected format "
                             f"'foilsim.lqr.Lqr', version {STATE_VERSION}")
        n, xi = state.get("n"), state.get("x_int")
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"{COMPONENT}.set_state: n = {n!r}: allowed range is whole "
                             "numbers >= 0")
        if not isinstance(xi, float) or not math.isfinite(xi):
            raise ValueError(f"{COMPONENT}.set_state: x_int = {xi!r}: must be a finite float")
        self._n, self._xi = n, xi

    def step_values(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current sample (d_hat and excess are validated, not used).

        Parameters
        ----------
        x1, x2 : pairs
            [z, theta] (m, rad) and [z_dot, theta_dot] (m/s, rad/s).
        xd, xd_dot, xd_ddot : pairs
            Reference [z_ref, theta_ref] and its first two derivatives.

        Returns
        -------
        (cmd_fore, cmd_aft, x_I, 0.0, 0.0) : floats ([rad], [rad], [m s]).
        """
        vals = (x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)
        if not float_pairs(vals):
            vals = tuple(checked_pair(f"{COMPONENT}.step", name, v) for name, v in zip(
                ("x1", "x2", "xd", "xd_dot", "xd_ddot", "d_hat", "excess"), vals, strict=True))
        (z, th), (zd, thd), (zr, thr), (zrd, thrd), (zrdd, thrdd) = vals[:5]
        e0, e1, e2, e3, xi = z - zr, th - thr, zd - zrd, thd - thrd, self._xi
        (c00, c01, c02, c03, c04, c05), (c10, c11, c12, c13, c14, c15) = self._ff
        (k00, k01, k02, k03, k04), (k10, k11, k12, k13, k14) = self._k
        u0 = (c00 * zr + c01 * thr + c02 * zrd + c03 * thrd + c04 * zrdd + c05 * thrdd
              - (k00 * e0 + k01 * e1 + k02 * e2 + k03 * e3 + k04 * xi))
        u1 = (c10 * zr + c11 * thr + c12 * zrd + c13 * thrd + c14 * zrdd + c15 * thrdd
              - (k10 * e0 + k11 * e1 + k12 * e2 + k13 * e3 + k14 * xi))
        if not (math.isfinite(u0) and math.isfinite(u1)):
            raise ValueError(f"{COMPONENT}.step: non-finite command at sample {self._n} "
                             f"(cmd = [{u0!r}, {u1!r}]); inputs out of range")
        lim = self._limit  # the command is bounded by the flap the design allows
        u0, u1 = min(max(u0, -lim), lim), min(max(u1, -lim), lim)
        if self._integral:
            self._xi = xi + self.h * e0
        self._n += 1
        return u0, u1, xi, 0.0, 0.0
