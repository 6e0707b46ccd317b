"""Benchmark of the fixed-step Grunwald-Letnikov operators (docs/model.md section 5).

Prints, measured in one run, for orders -0.9, -0.4, 0.5, 0.9 and history lengths n = 1e3, 1e4,
1e5, 1e6 (``--quick``: 1e3 and 3e3, a smoke run used by tests/unit/test_fractional.py):

- per-step time [us] of ``memory="bounded"`` and ``memory="full"`` at history length n: the
  operator is brought to n samples (bounded: stepped through them; full: history prefilled with
  ``set_state``), its state saved, then a batch of steps is timed several times from that same state
  (``set_state`` before each repetition) and the fastest repetition is kept (the box is shared);
- max relative error max_{m<n} |y_m - y_ref,m| / max_{m<n} |y_ref,m| against full-memory GL
  (``gl_reference``, FFT convolution, itself checked against the direct sum in the tests), on a
  smooth input sin(t) + t and on a seeded random walk, h = 1 ms; for full memory the error is
  measured by stepping it (up to n = 1e5; 1e6 would need 5e11 multiply-adds);
- the ratio t(1e6)/t(1e3) for both memories and the state size in bytes;
- the relative error of the SOE tail weights against the exact weights (long-double recurrence).

BLAS is pinned to one thread (environment variables set before numpy is imported; threadpoolctl
is used as well when installed).

Run: ``.venv/bin/python bench/fractional.py [--quick]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import gc  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from foilsim.fractional import (  # noqa: E402
    WINDOW,
    GrunwaldLetnikov,
    gl_reference,
    soe_tail,
)

ORDERS = (-0.9, -0.4, 0.5, 0.9)
STEP = 1e-3  # [s] sampling step of the test signals (plant internal step, docs/model.md section 8)
SEED = 20250101  # random-walk seed
TARGET_ERROR = 1e-8  # required max relative error of the bounded memory
TARGET_RATIO = 1.2  # required bounded t(1e6)/t(1e3): O(1) work per step


def _blas_limits():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return None
    return threadpool_limits(limits=1)


def inputs(n):
    """The two test inputs of length n: smooth sin(t) + t and a seeded random walk."""
    t = np.arange(n) * STEP
    rng = np.random.default_rng(SEED)
    return {"smooth": np.sin(t) + t, "walk": np.cumsum(rng.standard_normal(n))}


def _time_interleaved(jobs, x, reps):
    """Fastest per-step time [us] of each job, measured in interleaved rounds.

    Each job is (key, op, state, start, batch): ``batch`` steps from ``state`` (at sample
    ``start``). Rounds over all jobs, ``set_state`` before every batch, gc off, fastest round kept,
    so that load changes on the shared box affect all history lengths alike.
    """
    best = {key: np.inf for key, *_ in jobs}
    samples = {key: [float(v) for v in x[start : start + batch]]
               for key, _, _, start, batch in jobs}
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(reps):
            for key, op, state, _, batch in jobs:
                op.set_state(state)
                step = op.step
                xs = samples[key]
                t0 = time.perf_counter()
                for v in xs:
                    step(v)
                best[key] = min(best[key], (time.perf_counter() - t0) / batch * 1e6)
    finally:
        if gc_was_enabled:
            gc.enable()
    return best


def _rel_err(y, ref):
    return float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))


def bench_bounded(order, x, checkpoints, batch, reps):
    """Run bounded memory over x up to each checkpoint n: per-step time, error, state bytes.

    The error at n is taken against ``gl_reference`` of the first n samples (computing the FFT
    reference on the prefix keeps its rounding relative to the outputs up to n).
    """
    op = GrunwaldLetnikov(order, STEP, memory="bounded")
    y = np.empty(max(checkpoints))
    jobs, errors, nbytes = [], {}, {}
    done = 0
    for n in checkpoints:
        for m in range(done, n):
            y[m] = op.step(float(x[m]))
        done = n
        jobs.append((n, op, op.get_state(), n, batch))
        nbytes[n] = op.state_nbytes
        errors[n] = _rel_err(y[:n], gl_reference(x[:n], order, STEP))
    times = _time_interleaved(jobs, x, reps)
    return times, errors, nbytes


def bench_full(order, x, checkpoints, reps):
    """Per-step time [us] and state bytes of full memory with its history prefilled to n."""
    jobs, nbytes = [], {}
    shifted = order > 0  # Caputo derivative: the history holds x - x0
    for n in checkpoints:
        op = GrunwaldLetnikov(order, STEP, memory="full")
        state = op.get_state()
        hist = x[:n] - x[0] if shifted else x[:n]
        state.update(n=n, x0=[float(x[0])], history=hist[:, None].tolist())
        op.set_state(state)
        jobs.append((n, op, state, n, int(max(20, min(2000, 2e7 / n)))))
        nbytes[n] = op.state_nbytes
    return _time_interleaved(jobs, x, reps), nbytes


def full_errors(order, x, checkpoints, err_max_n):
    """Error of stepped full memory against the FFT reference, for n <= err_max_n."""
    stepped = [n for n in checkpoints if n <= err_max_n]
    if not stepped:
        return {}
    op = GrunwaldLetnikov(order, STEP, memory="full")
    y = np.array([op.step(float(v)) for v in x[: max(stepped)]])
    return {n: _rel_err(y[:n], gl_reference(x[:n], order, STEP)) for n in stepped}


def weight_errors(order, max_lag):
    """Max relative error of the SOE tail weights for lags in the tail up to max_lag."""
    beta = order - 1.0 if order > 0 else order
    first = WINDOW if order > 0 else WINDOW + 1  # first lag covered by the tail
    d, coef = soe_tail(beta, first - 1)
    f = np.empty(max_lag + 1, dtype=np.longdouble)
    f[0] = 1.0
    f[1:] = 1.0 - (np.longdouble(beta) + 1.0) / np.arange(1, max_lag + 1, dtype=np.longdouble)
    exact = np.cumprod(f)
    lags = np.unique(
        np.r_[np.arange(first, min(max_lag, 4000) + 1), np.geomspace(4000, max_lag, 2000)]
    ).astype(np.int64)
    lags = lags[(lags >= first) & (lags <= max_lag)]
    # mode k at lag j carries coef_k (1 - d_k)^(j - first); log1p keeps tiny d_k exact
    approx = np.exp(np.outer(lags - first, np.log1p(-d))) @ coef
    ref = exact[lags].astype(float)
    return float(np.max(np.abs(approx - ref) / ref)), coef.size


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run (n = 1e3, 3e3)")
    args = parser.parse_args(argv)
    limits = _blas_limits()
    if args.quick:
        checkpoints, batch, reps, err_max_n = [1000, 3000], 500, 3, 3000
    else:
        checkpoints, batch, reps, err_max_n = [1000, 10_000, 100_000, 1_000_000], 2000, 7, 100_000
    n_total = max(checkpoints) + batch + 2000
    signals = inputs(n_total)
    t_start = time.perf_counter()
    print(f"Grunwald-Letnikov operators, h = {STEP} s, window L = {WINDOW}, BLAS threads pinned "
          f"to 1 (threadpoolctl: {'yes' if limits is not None else 'no, env vars'})")
    print("errors: max|y - y_ref| / max|y_ref| over the first n samples, y_ref = full-memory GL")
    worst_err, worst_ratio, bytes_equal, full_ratios = 0.0, 0.0, True, []
    for order in ORDERS:
        werr, modes = weight_errors(order, max(checkpoints))
        print(f"\norder {order:+.1f}: {modes} modes, SOE tail-weight rel. error <= {werr:.1e} "
              f"(lags <= {max(checkpoints):.0e})")
        print(f"  {'n':>8} {'input':>7} | {'bounded us':>10} {'bounded err':>11} "
              f"{'bytes':>6} | {'full us':>9} {'full err':>9} {'bytes':>9}")
        full_t = None
        for name, x in signals.items():
            bt, be, bb = bench_bounded(order, x, checkpoints, batch, reps)
            if full_t is None:  # full-memory timing does not depend on the input
                full_t, full_b = bench_full(order, x, checkpoints, reps)
            fe = full_errors(order, x, checkpoints, err_max_n)
            for n in checkpoints:
                fe_s = f"{fe[n]:9.1e}" if n in fe else f"{'n/a':>9}"
                print(f"  {n:8.0e} {name:>7} | {bt[n]:10.2f} {be[n]:11.1e} {bb[n]:6d} | "
                      f"{full_t[n]:9.2f} {fe_s} {full_b[n]:9d}")
            worst_err = max(worst_err, max(be.values()))
            lo, hi = min(checkpoints), max(checkpoints)
            ratio = bt[hi] / bt[lo]
            worst_ratio = max(worst_ratio, ratio)
            bytes_equal &= len(set(bb.values())) == 1
            print(f"  {'':8} {name:>7} | t({hi:.0e})/t({lo:.0e}): bounded {ratio:.2f}, "
                  f"full {full_t[hi] / full_t[lo]:.1f}")
            full_ratios.append(full_t[hi] / full_t[lo])
    print("\nsummary")
    print(f"  worst bounded max rel error (all orders, both inputs, n <= {max(checkpoints):.0e}):"
          f" {worst_err:.2e}  (target <= {TARGET_ERROR:.0e}: "
          f"{'PASS' if worst_err <= TARGET_ERROR else 'FAIL'})")
    print(f"  worst bounded t(n_max)/t(n_min): {worst_ratio:.2f}  (target <= {TARGET_RATIO}: "
          f"{'PASS' if worst_ratio <= TARGET_RATIO else 'FAIL'}); full memory: "
          f"{min(full_ratios):.1f}..{max(full_ratios):.1f}")
    print(f"  bounded state bytes equal at every n: {bytes_equal}")
    print(f"  wall time {time.perf_counter() - t_start:.1f} s")
    return 0 if worst_err <= TARGET_ERROR and bytes_equal else 1



if __name__ == "__main__":
    sys.exit(main())
