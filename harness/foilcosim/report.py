"""The comparison report ``results/report.md``: our tables beside the paper's, figures, claims.

Reads what the studies wrote (``<out>/<study>/*.csv`` and ``run_info.json``, see
:mod:`foilcosim.studies`), so it can be re-run on its own (``foilcosim report``). Sections: run
settings (seeds, step, windows, wall times, failures), the observer study (paper Table 2,
Figs 3-6), the controller comparison (Tables 3-6, Figs 7-14, flap chattering), tracking
(Figs 15-16, convergence times), the saturation scenario, and the paper's claims checked against
our numbers, each stated as measured TRUE or FALSE with the numbers behind it (nothing is tuned to
make a claim hold; criteria are fixed here, in :data:`CLAIM_CRITERIA`).

:data:`PAPER` holds the paper's published numbers (Niu et al. 2025, Sec. 4), keyed by table. The
paper's Tables 3-6 label the proposed controller "FO-TSMC2" and the FOTSMC "FO-TSMC"; the text
(Sec. 4.2: "AFONTSMC ... about threefold greater than TSMC") identifies FO-TSMC2 with AFONTSMC.
Units: heave [m], pitch [deg] (Tables 5-6 pitch values of 0.28-0.94 can only be degrees for a
craft whose heave error is 3-8 cm), observer RMSE in the paper's force/moment channels (our
normalized heave [m/s^2] and pitch [rad/s^2] channels of DESIGN section 3), times [s].
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from foilcosim.fmubuild import ROOT

__all__ = ["PAPER", "CLAIM_CRITERIA", "check_claims", "write_report"]

_ANGLES = (30, 60, 90, 120, 150)


def _row(*values: float) -> dict[int, float]:
    return dict(zip(_ANGLES, values, strict=True))


PAPER: dict[str, Any] = {
    "table2": {  # RMSE of the disturbance estimate vs g = diag(g1, g2), paper Table 2
        "g": [(2.0, 12.0), (5.0, 12.0), (10.0, 12.0), (15.0, 12.0), (18.0, 12.0),
              (10.0, 5.0), (10.0, 9.0), (10.0, 15.0)],
        "rows": [(0.8061, 0.1666), (0.3834, 0.1642), (0.1858, 0.1586), (0.2114, 0.1682),
                 (0.2381, 0.1594), (0.4947, 0.2699), (0.2302, 0.1899), (0.1925, 0.1677)],
    },
    "table3": {"title": "RMSE of heave motion [m]", "rows": {  # paper Table 3
        "afontsmc": _row(0.038, 0.032, 0.041, 0.029, 0.036),
        "fotsmc": _row(0.042, 0.035, 0.048, 0.035, 0.038),
        "tsmc": _row(0.053, 0.076, 0.066, 0.071, 0.068)}},
    "table4": {"title": "Error mean of heave motion [m]", "rows": {  # paper Table 4
        "afontsmc": _row(0.033, 0.025, 0.033, 0.023, 0.028),
        "fotsmc": _row(0.036, 0.028, 0.037, 0.027, 0.031),
        "tsmc": _row(0.056, 0.063, 0.054, 0.056, 0.054)}},
    "table5": {"title": "RMSE of pitch angle [deg]", "rows": {  # paper Table 5
        "afontsmc": _row(0.283, 0.372, 0.337, 0.351, 0.380),
        "fotsmc": _row(0.307, 0.428, 0.349, 0.372, 0.392),
        "tsmc": _row(0.551, 0.935, 0.620, 0.788, 0.901)}},
    "table6": {"title": "Error mean of pitch angle [deg]", "rows": {  # paper Table 6
        "afontsmc": _row(0.207, 0.295, 0.259, 0.262, 0.290),
        "fotsmc": _row(0.232, 0.316, 0.267, 0.288, 0.319),
        "tsmc": _row(0.415, 0.785, 0.509, 0.691, 0.719)}},
    "convergence": {  # tracking convergence times [s], paper Sec. 4.2 (Figs 15-16)
        "case1": {"afontsmc": 2.6, "fotsmc": 2.9, "tsmc": 3.2},
        "case2": {"afontsmc": 2.8, "fotsmc": 3.1, "tsmc": 3.3},
    },
}

CLAIM_CRITERIA = {
    "ratio_range": (2.0, 4.0),  # "approximately threefold": TSMC/AFONTSMC RMSE ratio in [2, 4]
    "margin": 0.01,  # "a better than b": a < (1 - margin) b; closer values count as a tie
}


def _better(a: float, b: float) -> bool:
    """a is better (smaller) than b by more than the margin of CLAIM_CRITERIA (NaN: False)."""
    return math.isfinite(a) and math.isfinite(b) and a < (1.0 - CLAIM_CRITERIA["margin"]) * b


def _ordered(v: Sequence[float]) -> bool:
    """v[0] better than v[1] better than v[2] ..."""
    return all(_better(x, y) for x, y in zip(v, v[1:], strict=False))

_LABELS = {"tsmc": "TSMC", "fotsmc": "FOTSMC", "afontsmc": "AFONTSMC"}
_KEYS = {v: k for k, v in _LABELS.items()}
_ORDER = ("afontsmc", "fotsmc", "tsmc")  # the paper's claimed order, best first


def _read(path: Path) -> list[dict[str, str]] | None:
    if not path.is_file():
        return None
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def _num(text: str | None) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _f(x: float, digits: int = 3) -> str:
    """Fixed decimals, but 3 significant digits below 0.01 (our errors are mm and mdeg)."""
    if x is None or math.isnan(x):
        return "n/a"
    if 0.0 < abs(x) < 0.01:
        return f"{x:.3g}"
    return f"{x:.{digits}f}"


def _cell(value: Any) -> str:
    return str(value).replace("|", "\\|")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(map(_cell, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(_cell, r)) + " |" for r in rows]
    return "\n".join(lines)


def _figures(out: Path, study: str) -> list[str]:
    folder = out / study
    if not folder.is_dir():
        return []
    def key(p: Path):
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.stem)]

    return [f"![{p.stem}]({study}/{p.name})" for p in sorted(folder.glob("*.png"), key=key)]


def _info(out: Path, study: str) -> dict | None:
    path = out / study / "run_info.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


# ---------------------------------------------------------------------------------------------
# claims
# ---------------------------------------------------------------------------------------------
def _comparison_means(out: Path) -> dict[str, dict[tuple[str, float], float]] | None:
    rows = _read(out / "comparison" / "summary.csv")
    if rows is None:
        return None
    means: dict[str, dict[tuple[str, float], float]] = {}
    for r in rows:
        means.setdefault(r["metric"], {})[(r["controller"], _num(r["angle_deg"]))] = _num(
            r["mean"])
    return means


def _seed_orderings(out: Path, metric: str) -> dict[float, tuple[int, int]]:
    """Per angle: (seeds where AFONTSMC < FOTSMC < TSMC holds, seeds with all three ok)."""
    rows = _read(out / "comparison" / "metrics.csv") or []
    by: dict[tuple[float, str], dict[str, float]] = {}
    for r in rows:
        by.setdefault((_num(r["angle_deg"]), r["seed"]), {})[r["controller"]] = _num(r[metric])
    counts: dict[float, list[int]] = {}
    for (angle, _), vals in by.items():
        c = counts.setdefault(angle, [0, 0])
        v = [vals.get(k, math.nan) for k in _ORDER]
        if all(math.isfinite(x) for x in v):
            c[1] += 1
            c[0] += int(_ordered(v))
    return {a: (c[0], c[1]) for a, c in sorted(counts.items())}


def check_claims(out: str | os.PathLike) -> list[dict[str, Any]]:
    """Check the paper's claims against the study results under `out`.

    Returns
    -------
    list of dict
        ``claim`` (text), ``holds`` (True, False or None when the data are missing) and
        ``evidence`` (the numbers, as text).
    """
    out = Path(out)
    claims: list[dict[str, Any]] = []

    def add(claim: str, holds: bool | None, evidence: str) -> None:
        claims.append({"claim": claim, "holds": holds, "evidence": evidence})

    means = _comparison_means(out)
    metrics = (("heave_rmse", "heave RMSE", "m"), ("heave_mean_abs", "heave mean abs(e)", "m"),
               ("pitch_rmse", "pitch RMSE", "deg"), ("pitch_mean_abs", "pitch mean abs(e)", "deg"))
    if means is None:
        add("AFONTSMC < FOTSMC < TSMC (Tables 3-6)", None, "comparison study not run")
    else:
        angles = sorted({a for (_, a) in means["heave_rmse"]})
        for key, label, unit in metrics:
            m = means[key]
            per = []
            ok_all = True
            for a in angles:
                v = [m.get((c, a), math.nan) for c in _ORDER]
                ok = _ordered(v)
                ok_all &= ok
                per.append(f"{a:g} deg: {' / '.join(_f(x, 4) for x in v)} "
                           f"{'ok' if ok else 'NO'}")
            seeds = _seed_orderings(out, key)
            seed_txt = ", ".join(f"{a:g} deg {k}/{n}" for a, (k, n) in seeds.items())
            add(f"AFONTSMC < FOTSMC < TSMC in {label} at every angle (means over seeds)", ok_all,
                f"AFONTSMC / FOTSMC / TSMC [{unit}]: " + "; ".join(per)
                + f". Order holds per seed: {seed_txt}")
        lo, hi = CLAIM_CRITERIA["ratio_range"]
        for key, label, _unit in metrics[::2]:
            m = means[key]
            ratios = [m.get(("tsmc", a), math.nan) / m.get(("afontsmc", a), math.nan)
                      for a in angles]
            finite = [r for r in ratios if math.isfinite(r)]
            mean_ratio = sum(finite) / len(finite) if finite else math.nan
            add(f"TSMC/AFONTSMC {label} ratio about 3 (criterion: mean over angles in "
                f"[{lo:g}, {hi:g}])", bool(finite) and lo <= mean_ratio <= hi,
                f"ratio per angle: {', '.join(_f(r, 2) for r in ratios)}; mean "
                f"{_f(mean_ratio, 2)} (paper: {_paper_ratio(key)})")
        rate = {c: [means["flap_fore_rate_rms"].get((c, a), math.nan) for a in angles]
                for c in _ORDER}
        rate_aft = {c: [means["flap_aft_rate_rms"].get((c, a), math.nan) for a in angles]
                    for c in _ORDER}
        smoother = all(
            _better(rate["afontsmc"][i], rate["tsmc"][i])
            and _better(rate_aft["afontsmc"][i], rate_aft["tsmc"][i])
            for i in range(len(angles))
        )
        add("AFONTSMC flaps smoother than TSMC's (lower RMS flap rate, both flaps, every angle)",
            smoother,
            "RMS flap rate fore/aft [deg/s], AFONTSMC vs TSMC: " + "; ".join(
                f"{a:g} deg: {_f(rate['afontsmc'][i], 1)}/{_f(rate_aft['afontsmc'][i], 1)} vs "
                f"{_f(rate['tsmc'][i], 1)}/{_f(rate_aft['tsmc'][i], 1)}"
                for i, a in enumerate(angles)))
    conv = _read(out / "tracking" / "convergence.csv")
    if conv is None:
        add("Convergence times AFONTSMC < FOTSMC < TSMC (Figs 15-16)", None,
            "tracking study not run")
    else:
        cells = []
        for r in conv:
            if (r["case"], r["condition"]) not in cells:
                cells.append((r["case"], r["condition"]))
        for case, cond in cells:
            rows = {_KEYS[r["controller"]]: r for r in conv
                    if r["case"] == case and r["condition"] == cond}
            v = [_num(rows[c]["settle_mean"]) if c in rows else math.nan for c in _ORDER]
            settled = [f"{rows[c]['settled']}/{rows[c]['runs']}" if c in rows else "0/0"
                       for c in _ORDER]
            peak = [_num(rows[c]["peak_error_mean"]) if c in rows else math.nan
                    for c in _ORDER]
            ok = _ordered(v)
            paper = PAPER["convergence"].get(case, {})
            add(f"{case}, {cond}: settling time AFONTSMC < FOTSMC < TSMC", ok,
                f"AFONTSMC / FOTSMC / TSMC: {' / '.join(_f(x, 2) for x in v)} s (settled "
                f"{', '.join(settled)} runs; peak abs(e) {' / '.join(_f(x, 4) for x in peak)} m); "
                f"paper {' / '.join(_f(paper.get(c, math.nan), 1) for c in _ORDER)} s")
    obs = _read(out / "observer" / "fndob_vs_dob.csv")
    if obs is None:
        add("FNDOB estimates better than DOB (Figs 4, 6)", None, "observer study not run")
    else:
        by = {r["observer"]: r for r in obs}
        f = [_num(by[k]["force_rmse_mean"]) for k in ("FNDOB", "DOB")]
        mo = [_num(by[k]["moment_rmse_mean"]) for k in ("FNDOB", "DOB")]
        add("FNDOB estimation error below DOB's in both channels (Figs 4, 6)",
            _better(f[0], f[1]) and _better(mo[0], mo[1]),
            f"RMSE FNDOB vs DOB: force {_f(f[0], 5)} vs {_f(f[1], 5)} m/s^2, moment "
            f"{_f(mo[0], 5)} vs {_f(mo[1], 5)} rad/s^2")
        t2 = _read(out / "observer" / "table2.csv") or []
        if t2:
            best_f = min(t2, key=lambda r: _num(r["force_rmse_mean"]))
            best_m = min(t2, key=lambda r: _num(r["moment_rmse_mean"]))
            name = lambda r: f"({_num(r['g_z']):g}, {_num(r['g_theta']):g})"  # noqa: E731
            add("g = (10, 12) gives the smallest RMSE in both channels (Table 2)",
                name(best_f) == "(10, 12)" and name(best_m) == "(10, 12)",
                f"smallest force RMSE at g = {name(best_f)}, smallest moment RMSE at "
                f"g = {name(best_m)}")
    sat = _read(out / "saturation" / "saturation.csv")
    if sat is None:
        add("Anti-windup helps under saturation (AFONTSMC better than FOTSMC)", None,
            "saturation study not run")
    else:
        scenarios = []
        for r in sat:
            if r["scenario"] not in scenarios:
                scenarios.append(r["scenario"])
        a, fo, noaw = "AFONTSMC", "FOTSMC", "AFONTSMC w/o anti-windup"
        for sc in scenarios:
            by = {r["variant"]: r for r in sat if r["scenario"] == sc}
            h = {k: _num(r["heave_rmse_mean"]) for k, r in by.items()}
            p = {k: _num(r["pitch_rmse_mean"]) for k, r in by.items()}
            nan = math.nan
            add(f"Saturation '{sc}': AFONTSMC heave and pitch RMSE below FOTSMC's",
                _better(h.get(a, nan), h.get(fo, nan)) and _better(p.get(a, nan), p.get(fo, nan)),
                "heave RMSE [m] / pitch RMSE [deg]: " + "; ".join(
                    f"{k}: {_f(h[k], 4)} / {_f(p[k], 4)}" for k in by))
            if noaw in by:
                add(f"Saturation '{sc}': AFONTSMC with anti-windup better than without "
                    "(heave and pitch RMSE)",
                    _better(h.get(a, nan), h[noaw]) and _better(p.get(a, nan), p[noaw]),
                    f"with: {_f(h.get(a, nan), 4)} m / {_f(p.get(a, nan), 4)} deg; without: "
                    f"{_f(h[noaw], 4)} m / {_f(p[noaw], 4)} deg")
    return claims


def _paper_ratio(key: str) -> str:
    table = {"heave_rmse": "table3", "pitch_rmse": "table5"}[key]
    rows = PAPER[table]["rows"]
    ratios = [rows["tsmc"][a] / rows["afontsmc"][a] for a in _ANGLES]
    return f"{min(ratios):.2f}-{max(ratios):.2f}, mean {sum(ratios) / len(ratios):.2f}"


# ---------------------------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------------------------
def _settings_section(out: Path, studies: Sequence[str], compare_wall: float | None) -> str:
    rows = []
    failures = []
    for s in studies:
        info = _info(out, s)
        if info is None:
            rows.append([s, "not run", "", "", "", "", ""])
            continue
        st = info["settings"]
        horizon, window = f"0 to {info.get('stop_s', '')}", st["window_start_s"]
        if s in ("tracking", "saturation"):
            horizon = f"t_s - {info.get('lead_s')} to t_s + {info.get('after_s')}"
            window = "t_s"
        rows.append([s, info["n_runs"], ",".join(map(str, st["seeds"])), st["step_s"],
                     window, horizon, f"{info['wall_time_s']:.1f}"])
        failures += [f"- {s}: {f}" for f in info["failures"]]
    text = [_md_table(["study", "runs", "seeds", "macro step [s]", "metrics window t >= [s]",
                       "runs span [s]", "wall time [s]"], rows)]
    if compare_wall is not None:
        text.append(f"\nTotal wall time of `foilcosim compare`: {compare_wall:.1f} s.")
    text.append("\nFailed runs: " + ("none." if not failures else "\n" + "\n".join(failures)))
    return "\n".join(text)


def _observer_section(out: Path) -> str:
    t2 = _read(out / "observer" / "table2.csv")
    if t2 is None:
        return "Not run (`foilcosim observer-study`)."
    info = _info(out, "observer") or {}
    rows = []
    for r in t2:
        rows.append([f"({_num(r['g_z']):g}, {_num(r['g_theta']):g})",
                     _pm(r, "force_rmse", 4), _f(_num(r["paper_force_rmse"]), 4),
                     _pm(r, "moment_rmse", 4), _f(_num(r["paper_moment_rmse"]), 4)])
    text = [
        f"AFONTSMC in the loop with FNDOB g = (10, 12); Hs {info.get('hs_m', 1.5)} m, "
        f"chi {info.get('angle_deg', 60)} deg. Extra observers read the same signals and drive "
        "nothing. Ours: mean ± std over seeds; force channel in m/s^2 and moment channel in "
        "rad/s^2 (normalized model, DESIGN section 3).",
        "",
        "**Table 2** (RMSE of the disturbance estimate)",
        "",
        _md_table(["g", "force RMSE (ours)", "force (paper)", "moment RMSE (ours)",
                   "moment (paper)"], rows),
    ]
    vs = _read(out / "observer" / "fndob_vs_dob.csv") or []
    if vs:
        text += ["", "**FNDOB vs DOB** (g = (10, 12))", "", _md_table(
            ["observer", "force RMSE", "force mean abs", "moment RMSE", "moment mean abs"],
            [[r["observer"], _pm(r, "force_rmse", 5), _f(_num(r["force_mean_abs_mean"]), 5),
              _pm(r, "moment_rmse", 5), _f(_num(r["moment_mean_abs_mean"]), 5)] for r in vs])]
    text += ["", *_figures(out, "observer")]
    return "\n".join(text)


def _pm(r: Mapping[str, str], base: str, digits: int) -> str:
    mean, std = _num(r.get(f"{base}_mean")), _num(r.get(f"{base}_std"))
    if math.isnan(mean):
        return "n/a"
    return _f(mean, digits) if math.isnan(std) else f"{_f(mean, digits)} ± {_f(std, digits)}"


def _comparison_section(out: Path) -> str:
    info = _info(out, "comparison")
    if info is None:
        return "Not run (`foilcosim compare-controllers`)."
    text = [f"Regulation to zero, Hs {info['hs_m']} m, {info['stop_s']} s runs, metrics eq (38) "
            f"over t >= {info['settings']['window_start_s']} s; ours mean ± std over seeds "
            f"{info['settings']['seeds']} (paper in parentheses)."]
    for key in ("table3", "table4", "table5", "table6"):
        files = sorted((out / "comparison").glob(f"{key}_*.csv"))
        if not files:
            continue
        rows = _read(files[0]) or []
        angles = [c[: -len("deg_mean")] for c in rows[0] if c.endswith("deg_mean")] if rows else []
        digits = 4 if key in ("table3", "table4") else 3
        body = []
        for r in rows:
            cells = [r["controller"]]
            for a in angles:
                cells.append(f"{_pm(r, a + 'deg', digits)} ({_f(_num(r[a + 'deg_paper']), 3)})")
            body.append(cells)
        text += ["", f"**Table {key[-1]}**: {PAPER[key]['title']}", "",
                 _md_table(["controller", *(f"{a} deg" for a in angles)], body)]
    flaps = _read(out / "comparison" / "flaps.csv") or []
    if flaps:
        text += ["", "**Flaps (chattering)**: mean over seeds and angles", "", _md_table(
            ["controller", "RMS fore [deg]", "RMS aft [deg]", "RMS rate fore [deg/s]",
             "RMS rate aft [deg/s]", "max fore [deg]", "max aft [deg]", "saturated fore",
             "saturated aft"],
            [[r["controller"], *(_f(_num(r[c]), 3) for c in list(r)[1:])] for r in flaps])]
    text += ["", *_figures(out, "comparison")]
    return "\n".join(text)


def _tracking_section(out: Path) -> str:
    conv = _read(out / "tracking" / "convergence.csv")
    if conv is None:
        return "Not run (`foilcosim tracking`)."
    info = _info(out, "tracking") or {}
    band = info.get("band_m", 0.01)
    text = [
        f"z_ref = 0.1 tanh((t - t_s)/0.1) (t_s = 30 s case 1, 50 s case 2); each run starts "
        f"{info.get('lead_s', 5)} s before the step with the craft at rest on the reference "
        f"(z0 = -0.1 m) and ends {info.get('after_s', 20)} s after it. Conditions: 'waves' = "
        f"Hs {info.get('hs_m_waves', 1.5)} m, chi {info.get('angle_deg_waves', 60)} deg, the "
        "system as wired (the reference's first and second derivatives feed the controller and "
        "the observer); '*_setpoint' = the same step with those derivative connections removed "
        "(a set-point step without feed-forward). "
        f"Band |z - z_ref| <= {band:g} m (5 % of the 0.2 m step). Settling time: from t_s "
        "until the error stays in the band to the end of the run (n/a: never). Reaching time: "
        "0 if the error never leaves the band while the reference moves, else from t_s to the "
        "first sample in the band at or after t_s + 0.3 s. Mean ± std over seeds; the paper's "
        "convergence time beside.",
        "",
        _md_table(["case", "condition", "controller", "settled/runs", "settling [s]",
                   "reaching [s]", "peak abs(e) [m]", "RMSE after t_s + 5 s [m]", "paper [s]"],
                  [[r["case"], r["condition"], r["controller"], f"{r['settled']}/{r['runs']}",
                    _pm(r, "settle", 2), _pm(r, "reach", 2),
                    _f(_num(r["peak_error_mean"]), 4), _f(_num(r["track_rmse_mean"]), 5),
                    _f(_num(r["paper_time"]), 1)] for r in conv]),
        "", *_figures(out, "tracking"),
    ]
    return "\n".join(text)


def _saturation_section(out: Path) -> str:
    sat = _read(out / "saturation" / "saturation.csv")
    if sat is None:
        return "Not run (`foilcosim saturation`)."
    info = _info(out, "saturation") or {}
    sc = info.get("scenarios", {})
    desc = "; ".join(
        f"'{k}': Hs {v['hs_m']} m, " + (
            f"the case-1 tanh step (as wired), runs from t_s - {info.get('lead_s')} s to t_s + "
            f"{info.get('after_s')} s, metrics from t_s" if v["tanh_step"] else "regulation")
        for k, v in sc.items())
    text = [
        f"Beyond the paper (DESIGN section 4): flap limit ±{info.get('limit_deg')} deg and rate "
        f"limit {info.get('rate_limit_deg_s')} deg/s on both flaps, chi {info.get('angle_deg')} "
        f"deg. Scenarios: {desc}. Anti-windup switch of the AFONTSMC FMU: "
        f"`{info.get('antiwindup_switch') or 'none exposed'}`.",
        "",
        _md_table(["scenario", "variant", "heave RMSE [m]", "pitch RMSE [deg]",
                   "RMS rate fore [deg/s]", "RMS rate aft [deg/s]", "saturated fore",
                   "saturated aft", "settling [s]", "peak abs(e) [m]"],
                  [[r["scenario"], r["variant"], _pm(r, "heave_rmse", 4), _pm(r, "pitch_rmse", 4),
                    _pm(r, "flap_fore_rate_rms", 1), _pm(r, "flap_aft_rate_rms", 1),
                    _pm(r, "sat_fore", 3), _pm(r, "sat_aft", 3),
                    f"{_pm(r, 'settle_time', 2)} ({r.get('settled', '?')}/{r['n']} settled)",
                    _pm(r, "peak_error", 4)] for r in sat]),
        "", *_figures(out, "saturation"),
    ]
    return "\n".join(text)


def write_report(
    out: str | os.PathLike = ROOT / "results",
    compare_wall_time: float | None = None,
    path: str | os.PathLike | None = None,
) -> Path:
    """Write ``<out>/report.md`` from the study results under `out`.

    Parameters
    ----------
    out : path
        The results root the studies wrote into.
    compare_wall_time : float, optional
        Wall time of the whole ``foilcosim compare`` run [s], stated in the settings.
    path : path, optional
        Where to write (default ``<out>/report.md``).

    Returns
    -------
    Path
        The report written.
    """
    out = Path(out)
    claims = check_claims(out)
    verdict = {True: "**TRUE**", False: "**FALSE**", None: "not measured"}
    claim_rows = [[c["claim"], verdict[c["holds"]], c["evidence"]] for c in claims]
    studies = ("observer", "comparison", "tracking", "saturation")
    sections = [
        "# FSHC co-simulation: the paper's Section 4 reproduced through FMI/SSP",
        "",
        "Niu et al. (2025), AFONTSMC for a fully submerged hydrofoil craft. Runs: the SSP closed "
        "loop (HeightReference, HydrofoilPlant, DisturbanceObserver, controller, FlapActuator) "
        "on the harness master (Gauss-Seidel, fmpy). The paper's sea model and ours differ "
        "(DESIGN section 4), so only orderings and ratios are comparable, not absolute values. "
        "Nothing was tuned per controller to make a claim hold: all three share the common gains "
        "(docs/decisions.md).",
        "",
        "## Claims of the paper, checked",
        "",
        f"Criteria fixed in advance: 'A better (smaller) than B' means A < (1 - "
        f"{CLAIM_CRITERIA['margin']:g}) B on the means over seeds (closer values are a tie, so "
        f"the claim is FALSE); 'about 3 times' means a ratio in "
        f"[{CLAIM_CRITERIA['ratio_range'][0]:g}, {CLAIM_CRITERIA['ratio_range'][1]:g}]. The "
        "per-seed counts show how robust an ordering is.",
        "",
        _md_table(["claim", "measured", "evidence"], claim_rows),
        "",
        "## Run settings",
        "",
        _settings_section(out, studies, compare_wall_time),
        "",
        "## Observer study (Table 2, Figs 3-6)",
        "",
        _observer_section(out),
        "",
        "## Controller comparison (Tables 3-6, Figs 7-14)",
        "",
        _comparison_section(out),
        "",
        "## Tracking (Figs 15-16)",
        "",
        _tracking_section(out),
        "",
        "## Saturation-active scenario (beyond the paper)",
        "",
        _saturation_section(out),
        "",
    ]
    target = Path(path) if path is not None else out / "report.md"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text("\n".join(sections), encoding="utf-8")
    return target
