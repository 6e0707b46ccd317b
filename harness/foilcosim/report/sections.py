"""The report's per-study sections for one scenario folder (``<out>/<scenario>/<study>/``).

Each function reads the CSV tables and run_info.json a study wrote and returns Markdown; the
figure links are relative to the report (``<out>/report.md``), i.e. ``<scenario>/<study>/x.png``.
Heave errors are shown in mm, pitch in deg (the studies' CSV files keep SI m and deg).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from foilcosim.report.markdown import (
    ci,
    comparison_summary,
    figures,
    fmt,
    md_table,
    num,
    read_rows,
    run_info,
)
from foilcosim.report.paper import PAPER
from foilcosim.statistics import Interval
from foilcosim.studies.attribution import CHANGES, PARTS

__all__ = ["SECTIONS", "perturbation_overview", "perturbation_sentence", "settings_section"]


def _links(out: Path, scenario: str, study: str) -> list[str]:
    return figures(out, f"{scenario}/{study}")


def settings_section(out: Path, scenario: str, studies) -> str:
    """Seeds, step, windows, horizons, wall times and failures of each study."""
    rows, failures, lost = [], [], []
    for s in studies:
        info = run_info(out / scenario / s)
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
        lost += [f"- {s}: {f}" for f in info.get("lost_control", [])]
    text = [md_table(["study", "runs", "seeds", "macro step [s]", "metrics window t >= [s]",
                      "runs span [s]", "wall time [s]"], rows)]
    text.append("\nFailed runs (the tool could not run them): "
                + ("none." if not failures else "\n" + "\n".join(failures)))
    text.append("\nRuns that lost control (the craft left the plant's envelope: an outcome of "
                "the controller, counted in the tables and excluded from their means): "
                + ("none." if not lost else "\n" + "\n".join(lost)))
    return "\n".join(text)


def _observer(out: Path, scenario: str) -> str:
    folder = out / scenario / "observer"
    t2 = read_rows(folder / "table2.csv")
    if t2 is None:
        return "Not run (`foilcosim observer-study`)."
    info = run_info(folder) or {}
    rows = [[f"({num(r['g_z']):g}, {num(r['g_theta']):g})", ci(r, "force_rmse", 4),
             fmt(num(r["paper_force_rmse"]), 4), ci(r, "moment_rmse", 4),
             fmt(num(r["paper_moment_rmse"]), 4)] for r in t2]
    text = [
        f"AFONTSMC in the loop with FNDOB g = (10, 12); Hs {info.get('hs_m', 1.5)} m, "
        f"chi {info.get('angle_deg', 60)} deg. Extra observers read the same signals and drive "
        "nothing. Ours: seed mean [95 % interval] over "
        f"{len(info.get('settings', {}).get('seeds', []))} seed(s); force channel in m/s^2 and "
        "moment channel in rad/s^2 (normalized model, docs/model.md section 3).",
        "", "**Table 2** (RMSE of the disturbance estimate)", "",
        md_table(["g", "force RMSE (ours)", "force (paper)", "moment RMSE (ours)",
                  "moment (paper)"], rows),
    ]
    vs = read_rows(folder / "fndob_vs_dob.csv") or []
    if vs:
        text += ["", "**FNDOB vs DOB** (g = (10, 12))", "", md_table(
            ["observer", "force RMSE", "force mean abs", "moment RMSE", "moment mean abs"],
            [[r["observer"], ci(r, "force_rmse", 5), ci(r, "force_mean_abs", 5),
              ci(r, "moment_rmse", 5), ci(r, "moment_mean_abs", 5)] for r in vs])]
    return "\n".join([*text, "", *_links(out, scenario, "observer")])


def comparison_cells(out: Path, scenario: str, key: str) -> dict[str, dict[str, str]] | None:
    """Table `key` ('table3'..'table6') of a scenario: controller label -> row (CSV cells)."""
    files = sorted((out / scenario / "comparison").glob(f"{key}_*.csv"))
    rows = read_rows(files[0]) if files else None
    return None if rows is None else {r["controller"]: r for r in rows}


def _lost(row, angle: str) -> str:
    """' [k lost]' when k runs of the cell lost control (excluded from the mean)."""
    k = int(num(row.get(f"{angle}deg_lost")) or 0) if row.get(f"{angle}deg_lost") else 0
    return f" [{k} lost]" if k else ""


def _mean_rows(rows, columns, scale=None) -> list[list[str]]:
    """Rows of a per-variant table: label, runs (lost), seeds, 'mean [low, high]' per column."""
    scale = scale or {}
    return [[r["label"], f"{r['n']}" + (f" ({r['lost']} lost)" if num(r.get("lost")) else ""),
             r.get("seeds", ""), *(ci(r, c, 3, scale.get(c, 1.0)) for c in columns)]
            for r in rows]


def _comparison(out: Path, scenario: str) -> str:
    folder = out / scenario / "comparison"
    info = run_info(folder)
    if info is None:
        return "Not run (`foilcosim compare-controllers`)."
    seeds = info["settings"]["seeds"]
    text = [f"Regulation to zero, Hs {info['hs_m']} m, {info['stop_s']} s runs, metrics eq (38) "
            f"over t >= {info['settings']['window_start_s']} s; ours: mean [95 % interval] over "
            f"the n = {len(seeds)} seeds {seeds} (paper in parentheses). Heave in mm, pitch in "
            "deg."]
    for key in ("table3", "table4", "table5", "table6"):
        cells = comparison_cells(out, scenario, key)
        if not cells:
            continue
        first = next(iter(cells.values()))
        angles = [c[: -len("deg_mean")] for c in first if c.endswith("deg_mean")]
        heave = key in ("table3", "table4")
        scale, digits = (1e3, 2) if heave else (1.0, 3)
        body = [[label, *(f"{ci(r, a + 'deg', digits, scale)}{_lost(r, a)} "
                          f"({fmt(num(r[a + 'deg_paper']) * scale, digits)})" for a in angles)]
                for label, r in cells.items()]
        title = PAPER[key]["title"].replace("[m]", "[mm]")
        text += ["", f"**Table {key[-1]}**: {title}", "",
                 md_table(["controller", *(f"{a} deg" for a in angles)], body)]
    flaps = read_rows(folder / "flaps.csv") or []
    if flaps:
        cols = ["flap_fore_rms", "flap_aft_rms", "flap_fore_rate_rms", "flap_aft_rate_rms",
                "flap_fore_max", "flap_aft_max", "sat_fore", "sat_aft"]
        text += ["", "**Flaps (chattering)**: mean over seeds and angles [95 % interval over "
                 "the seeds' angle means]", "", md_table(
            ["controller", "runs", "seeds", "RMS fore [deg]", "RMS aft [deg]",
             "RMS rate fore [deg/s]", "RMS rate aft [deg/s]", "max fore [deg]",
             "max aft [deg]", "saturated fore", "saturated aft"], _mean_rows(flaps, cols))]
    zones = read_rows(folder / "zones.csv") or []
    if zones:
        cols = ["zone_ec_z", "zone_ec_theta", "zone_eps_z", "zone_eps_theta"]
        text += ["", "**Regularised zones**: fraction of the metrics window inside |e1| < e_c "
                 "(the terminal term beta sig^(p/q)(e1) is its linear-cubic regularisation "
                 "there) and |S| < eps (the reaching law's sig^m(S) and tanh(S/eps) act "
                 "linearly there), e1 from what the controller sees; mean over seeds and "
                 "angles [95 % interval over the seeds' angle means]. A fraction near 1 means "
                 "that term acted linearly, not as a terminal/power law, in that channel.", "",
                 md_table(["controller", "runs", "seeds", "abs(e_z) < e_c", "abs(e_theta) < e_c",
                           "abs(S_z) < eps", "abs(S_theta) < eps"], _mean_rows(zones, cols))]
    variants = read_rows(folder / "variants.csv") or []
    if variants:
        cols = ["heave_rmse", "pitch_rmse", "flap_fore_rate_rms", "flap_aft_rate_rms",
                "flap_fore_max", "flap_aft_max"]
        text += ["", f"**Controller variants** at chi = {info.get('variant_angle_deg')} deg "
                 "(mean [95 % interval] over seeds; heave in mm). TSMC is the full-order "
                 "continuous law by default; 'TSMC first-order sign law' is the "
                 "discontinuous variant. Tables 3-6 use FOTSMC = the plain fractional TSMC "
                 "(fixed gains, d_hat fed forward); "
                 "'FOTSMC = AFONTSMC w/o compensation' is the other reading of the paper's "
                 "'FOTSMC without saturation compensation'.", "", md_table(
                     ["variant", "runs", "seeds", "heave RMSE [mm]", "pitch RMSE [deg]",
                      "RMS rate fore [deg/s]", "RMS rate aft [deg/s]", "max fore [deg]",
                      "max aft [deg]"], _mean_rows(variants, cols, {"heave_rmse": 1e3}))]
    return "\n".join([*text, "", *_links(out, scenario, "comparison")])


def _tracking(out: Path, scenario: str) -> str:
    folder = out / scenario / "tracking"
    conv = read_rows(folder / "convergence.csv")
    if conv is None:
        return "Not run (`foilcosim tracking`)."
    info = run_info(folder) or {}
    text = [
        f"z_ref = 0.1 tanh((t - t_s)/0.1) (t_s = 30 s case 1, 50 s case 2); each run starts "
        f"{info.get('lead_s', 5)} s before the step with the craft at rest on the reference "
        f"(z0 = -0.1 m) and ends {info.get('after_s', 15)} s after it. Conditions: 'waves' "
        f"(Hs {info.get('hs_m_waves', 1.5)} m, chi "
        f"{info.get('angle_deg_waves', 60)} deg) with the reference's first and second "
        "derivatives fed forward to the controller and the observer (the system as wired); "
        "'*_setpoint' = the same step with those connections removed (a set-point step; "
        "'calm_setpoint' in calm water). "
        "Settling time: from t_s until |z - z_ref| stays within the band to the end of the run "
        "(n/a: never), at two bands, 5 % (10 mm) and 2 % (4 mm) of the 0.2 m step; the paper "
        "does not state its band. With feed-forward the error may never leave a band: all "
        "times are then 0 and the ordering is not comparable. Reaching time (5 %): 0 if the "
        "error never leaves the band while the reference moves, else from t_s to the first "
        "sample in the band at or after t_s + 0.3 s. Mean [95 % interval] over seeds "
        "(settling: over the runs that settled, their count beside).",
        "",
        md_table(["case", "condition", "controller", "settling 5 % [s] (settled)",
                  "settling 2 % [s] (settled)", "reaching [s]", "peak abs(e) [mm]",
                  "RMSE after t_s + 5 s [mm]", "paper [s]"],
                 [[r["case"], r["condition"], r["controller"],
                   f"{ci(r, 'settle_time', 2)} ({r['settle_time_n']}/{r['runs']})",
                   f"{ci(r, 'settle_time_2pct', 2)} ({r['settle_time_2pct_n']}/{r['runs']})",
                   ci(r, "reach", 2), ci(r, "peak_error", 2, 1e3),
                   ci(r, "track_rmse", 3, 1e3), fmt(num(r["paper_time"]), 1)]
                  for r in conv]),
    ]
    return "\n".join([*text, "", *_links(out, scenario, "tracking")])


def _saturation(out: Path, scenario: str) -> str:
    folder = out / scenario / "saturation"
    sat = read_rows(folder / "saturation.csv")
    if sat is None:
        return "Not run (`foilcosim saturation`)."
    info = run_info(folder) or {}
    desc = "; ".join(
        f"'{k}': Hs {v['hs_m']} m, " + (
            f"the case-1 tanh step (as wired), runs from t_s - {info.get('lead_s')} s to t_s + "
            f"{info.get('after_s')} s, metrics from t_s" if v["tanh_step"] else "regulation")
        for k, v in info.get("tasks", {}).items())
    text = [
        f"Beyond the paper: flap limit ±{info.get('limit_deg')} deg and rate limit "
        f"{info.get('rate_limit_deg_s')} deg/s on both flaps (on top of the scenario's servo), "
        f"chi {info.get('angle_deg')} deg. Tasks: {desc}. Variants: "
        f"{', '.join(info.get('variants', {}).values())}. Mean [95 % interval] over seeds; "
        "heave in mm.",
        "",
        md_table(["task", "variant", "heave RMSE [mm]", "pitch RMSE [deg]",
                  "RMS rate fore [deg/s]", "RMS rate aft [deg/s]", "saturated fore",
                  "saturated aft", "settling 5 % [s]", "peak abs(e) [mm]"],
                 [[r["task"], r["variant"], ci(r, "heave_rmse", 2, 1e3), ci(r, "pitch_rmse", 4),
                   ci(r, "flap_fore_rate_rms", 1), ci(r, "flap_aft_rate_rms", 1),
                   ci(r, "sat_fore", 3), ci(r, "sat_aft", 3),
                   f"{ci(r, 'settle_time', 2)} ({r.get('settled', '?')}/{r['n']} settled)",
                   ci(r, "peak_error", 2, 1e3)] for r in sat]),
    ]
    return "\n".join([*text, "", *_links(out, scenario, "saturation")])


def _sensitivity(out: Path, scenario: str) -> str:
    folder = out / scenario / "sensitivity"
    rows = read_rows(folder / "sensitivity.csv")
    if rows is None:
        return "Not run (`foilcosim sensitivity`)."
    info = run_info(folder) or {}
    text = [
        "A sensitivity, never a default: our wave pitch moment is about 25 times smaller than "
        "the paper's (moment-channel observer error 0.0064 vs 0.159 rad/s^2 at g = (10, 12)), "
        "because the fore and aft foils' wave lift nearly balances about the CG. Here the wave "
        f"moment alone is multiplied by `{info.get('parameter')}` in "
        f"{info.get('moment_scales')} (chi {info.get('angle_deg')} deg, Hs {info.get('hs_m')} "
        "m, regulation); heave forcing unchanged. Mean [95 % interval] over seeds; paper Table 5 "
        "beside.",
        "",
        md_table(["moment scale", "controller", "runs", "heave RMSE [mm]", "pitch RMSE [deg]",
                  "moment observer RMSE [rad/s^2]", "RMS rate aft [deg/s]", "max aft [deg]",
                  "paper pitch RMSE [deg]"],
                 [[r["moment_scale"], r["controller"], r["n"], ci(r, "heave_rmse", 2, 1e3),
                   ci(r, "pitch_rmse", 4), ci(r, "obs_moment_rmse", 4),
                   ci(r, "flap_aft_rate_rms", 1), ci(r, "flap_aft_max", 2),
                   fmt(num(r["paper_pitch_rmse"]), 3)] for r in rows]),
    ]
    return "\n".join([*text, "", *_links(out, scenario, "sensitivity")])


def _summary_at(out: Path, scenario: str, angle: float) -> dict[tuple[str, str], dict]:
    """(variant, metric) -> summary row at `angle` from a scenario's comparison summary."""
    cells = comparison_summary(out / scenario) or {}
    return {(v, metric): r for metric, by in cells.items() for (v, a), r in by.items()
            if a == angle}


def _attribution(out: Path, scenario: str) -> str:
    folder = out / scenario / "attribution"
    rows = read_rows(folder / "attribution.csv")
    if rows is None:
        return ("Not run (`foilcosim attribution`; `foilcosim compare` runs it with the "
                "'physical' scenario).")
    info = run_info(folder) or {}
    angle = float(info.get("angle_deg", 60.0))
    parts = {(r["part"], r["controller"]): r for r in rows}
    ends = {"none (paper)": _summary_at(out, "paper", angle),
            "all (physical)": _summary_at(out, "physical", angle)}
    keys = {"TSMC": "tsmc", "FOTSMC": "fotsmc", "AFONTSMC": "afontsmc"}
    metrics = (("heave_rmse", "heave RMSE [mm]", 1e3, 2), ("pitch_rmse", "pitch RMSE [deg]",
               1.0, 4), ("flap_aft_rate_rms", "RMS aft flap rate [deg/s]", 1.0, 1))
    body = []
    for label, key in keys.items():
        for metric, what, scale, digits in metrics:
            cells = [ci(ends["none (paper)"].get((key, metric), {}), "", digits, scale)]
            for part in PARTS:
                r = parts.get((part, label))
                cells.append(ci(r, metric, digits, scale) if r else "n/a")
            cells.append(ci(ends["all (physical)"].get((key, metric), {}), "", digits, scale))
            for change in CHANGES:
                r = parts.get((change, label))
                cells.append(ci(r, metric, digits, scale) if r else "n/a")
            body.append([label, what, *cells])
    text = [
        f"What in the 'physical' scenario changes the results: the 'paper' loop at chi "
        f"{angle:g} deg, Hs 1.5 m, regulation, with one part of 'physical' alone: the flap "
        "servo (rate limit and lag), the motion sensor with raw samples to the controllers "
        "(noise, resolution, sampling, delay), the sensor with the state estimator, the pitch "
        "terminal zone in pitch units; none (the 'paper' comparison) and all (the 'physical' "
        "comparison); then 'physical' with one controller setting reverted: the pitch terminal "
        "zone back to the heave number, and AFONTSMC's compensator fed the servo's applied - "
        "commanded instead of eqs 17-18's position excess (n/a: the controller has no "
        "compensator). Mean [95 % interval] over the seeds of each (the comparison's count per "
        "scenario).", "",
        md_table(["controller", "metric", "none (paper)", *PARTS, "all (physical)", *CHANGES],
                 body),
    ]
    return "\n".join(text)


_PERTURBATION_METRICS = (  # metric, heading, scale to the display unit, digits
    ("heave_rmse", "heave RMSE [mm]", 1e3, 3), ("pitch_rmse", "pitch RMSE [deg]", 1.0, 3),
    ("flap_fore_rate_rms", "RMS rate fore [deg/s]", 1.0, 3),
    ("flap_aft_rate_rms", "RMS rate aft [deg/s]", 1.0, 3),
)


def _rel(x: float) -> str:
    """A relative change: 2 significant digits; 'lost' for inf (one run lost control)."""
    if math.isnan(x):
        return "n/a"
    return "lost" if math.isinf(x) else ("0" if x == 0.0 else f"{x:.2g}")


def _interval(r: Mapping[str, str], mean: str, low: str, high: str, scale: float,
              digits: int) -> str:
    return Interval(num(r[mean]), num(r[low]), num(r[high]), int(num(r["n"]) or 0)).text(
        scale, digits)


def _verdict_text(v: str, a: str, b: str) -> str:
    """A verdict of :func:`foilcosim.statistics.verdict` with the names of a and b."""
    return {"a < b": f"{a} < {b}", "a > b": f"{a} > {b}"}.get(v, v)


_CLAIM_METRIC_NAMES = {"heave_rmse": "heave RMSE", "pitch_rmse": "pitch RMSE"}


def _held(wide: list[dict[str, str]]) -> tuple[list[str], list[str]]:
    """The verdicts that hold across the variants, and the pairs whose verdict changes."""
    name = _CLAIM_METRIC_NAMES
    held = [f"{_verdict_text(r['across'].removeprefix('holds: '), r['a'], r['b'])} in "
            f"{name.get(r['metric'], r['metric'])}" for r in wide
            if r["across"].startswith("holds")]
    moved = [f"{r['a']} - {r['b']} in {name.get(r['metric'], r['metric'])}" for r in wide
             if r["across"] == "changes"]
    return held, moved


def _through(info: Mapping) -> str:
    """'through TSMC, ...': the controllers over the chaos threshold."""
    return f"through {', '.join(info.get('chaotic_controllers', [])) or 'n/a'}"


def perturbation_sentence(out: Path, scenario: str) -> str | None:
    """Whether the scenario is chaotic (the rule's numbers) and which verdicts hold across."""
    folder = out / scenario / "perturbation"
    info, wide = run_info(folder), read_rows(folder / "claims_across.csv")
    if info is None or wide is None:
        return None
    medians = ", ".join(f"{c} {_rel(m)}" for c, m in info["chaos_medians"].items())
    what = f"**chaotic** ({_through(info)})" if info["chaotic"] else "**not chaotic**"
    held, moved = _held(wide)
    text = (f"'{scenario}' is {what} by the rule (median relative change of heave RMSE for "
            f"z0 = 1e-12 m: {medians}; threshold {info['chaos_threshold']:g}). Verdicts that "
            f"hold across the four variants: {'; '.join(held) or 'none'}.")
    if moved:
        text += f" Verdicts that change with the variant: {'; '.join(moved)}."
    return text


def perturbation_overview(out: Path, scenarios) -> str | None:
    """One row per scenario: chaotic or not, the rule's medians, the verdicts that hold."""
    rows = []
    for sc in scenarios:
        folder = out / sc / "perturbation"
        info, wide = run_info(folder), read_rows(folder / "claims_across.csv")
        if info is None or wide is None:
            continue
        held, moved = _held(wide)
        rows.append([sc, f"yes ({_through(info)})" if info["chaotic"] else "no",
                     ", ".join(f"{c} {_rel(m)}" for c, m in info["chaos_medians"].items()),
                     "; ".join(held) or "none", "; ".join(moved) or "none"])
    if not rows:
        return None
    return md_table(["scenario", "chaotic", "median relative change of heave RMSE, z0 = 1e-12 m",
                     "verdicts that hold across z0 and h = 2.5 / 5 / 10 ms",
                     "verdicts that change"], rows)


def _perturbation(out: Path, scenario: str) -> str:
    folder = out / scenario / "perturbation"
    info = run_info(folder)
    changes = read_rows(folder / "changes.csv")
    claims = read_rows(folder / "claims.csv")
    wide = read_rows(folder / "claims_across.csv")
    if info is None or changes is None or claims is None or wide is None:
        return "Not run (`foilcosim perturbation`)."
    variants = info["variants"]
    desc = "; ".join(f"{v['label']} (h = {1e3 * v['step_s']:g} ms, plant RK4 step "
                     f"{1e3 * v['internal_step_s']:.4g} ms)" for v in variants.values())
    text = [
        f"Beyond the paper: how far single runs move. The three controllers at chi "
        f"{info['angle_deg']:g} deg, Hs {info['hs_m']:g} m, regulation, {info['stop_s']:g} s "
        f"runs, metrics over t >= {info['settings']['window_start_s']:g} s, seeds "
        f"{info['settings']['seeds']}; variants: {desc}. Per seed, the relative change "
        "|m' - m| / m against base ('lost': one of the two runs lost control), its median and "
        "max over seeds; and the paired mean change m' - m with its 95 % interval. Rule: "
        f"{info['chaos_rule']}. The step variants are another discretisation of the same loop "
        "(not part of the rule): they move a smooth loop too, by how much its metrics depend "
        "on h.", "", perturbation_sentence(out, scenario) or "", "",
        "**Relative change of single runs** (median / max over seeds)", "",
        md_table(["controller", "variant",
                  *(h.split(" [")[0] for _, h, _, _ in _PERTURBATION_METRICS)],
                 [[r[0]["controller"], variants[r[0]["variant"]]["label"],
                   *(f"{_rel(num(x['median_rel']))} / {_rel(num(x['max_rel']))}" for x in r)]
                  for r in _chunks(changes, len(_PERTURBATION_METRICS))]),
        "", "**Paired mean change m' - m** (95 % interval over seeds)", "",
        md_table(["controller", "variant", *(h for _, h, _, _ in _PERTURBATION_METRICS)],
                 [[r[0]["controller"], variants[r[0]["variant"]]["label"],
                   *(_interval(x, "change_mean", "change_low", "change_high", sc, d)
                     for x, (_, _, sc, d) in zip(r, _PERTURBATION_METRICS, strict=True))]
                  for r in _chunks(changes, len(_PERTURBATION_METRICS))]),
    ]
    cells = {(r["a"], r["b"], r["metric"], r["variant"]): r for r in claims}
    body = []
    for w in wide:
        scale = 1e3 if w["metric"] == "heave_rmse" else 1.0
        row = [f"{w['a']} - {w['b']}", w["metric"]]
        for v in variants:
            c = cells[(w["a"], w["b"], w["metric"], v)]
            row.append(f"{_interval(c, 'mean', 'low', 'high', scale, 3)}: "
                       f"{_verdict_text(c['verdict'], 'a', 'b')}")
        body.append([*row, w["across"]])
    text += ["", "**Claims across the perturbations**: paired difference a - b over the seeds "
             "(heave in mm, pitch in deg), 95 % interval, verdict (`foilcosim.statistics`); "
             "'holds' = the same decided verdict under all four variants.", "",
             md_table(["a - b", "metric", *(v["label"] for v in variants.values()), "across"],
                      body)]
    return "\n".join(text)


def _chunks(rows: list, size: int) -> list[list]:
    return [rows[i:i + size] for i in range(0, len(rows), size)]


SECTIONS = (  # study, heading, section function
    ("observer", "Observer study (Table 2, Figs 3-6)", _observer),
    ("comparison", "Controller comparison (Tables 3-6, Figs 7-14)", _comparison),
    ("tracking", "Tracking (Figs 15-16)", _tracking),
    ("saturation", "Saturation-active tasks (beyond the paper)", _saturation),
    ("sensitivity", "Pitch-disturbance sensitivity (beyond the paper)", _sensitivity),
    ("attribution", "Attribution: servo, sensor, estimator, zones (beyond the paper)",
     _attribution),
    ("perturbation", "Perturbations: z0 and macro step, which loop is chaotic (beyond the "
     "paper)", _perturbation),
)
