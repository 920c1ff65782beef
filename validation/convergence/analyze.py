#!/usr/bin/env python3
"""Analyze the time-step convergence study of the `paper` preset (run.sh).

Reads every `summary_seed<S>_dt<DT>.csv` in the results directory (default:
validation/convergence/results/, the directory run.sh copies the branches'
summaries into; see schemas/summary.md for the columns), and for each
observable averaged over the wet rotations computes, per dt, the mean over
seeds and the seed-to-seed standard error, the difference to the finest dt's
mean and whether it lies within 2 standard errors of that difference. It also
reports the cost per wet rotation at each dt.

Writes a markdown report to stdout and to RESULTS/convergence.md, and the
numbers to RESULTS/convergence.csv (long form, one row per observable and dt).

usage: analyze.py [RESULTS_DIR] [--work WORK_DIR] [--out OUT_DIR]
                  [--seeds 1 2 3] [--dts 1e-7 5e-8 2.5e-8 1.503620e-08]
                  [--wet-end 6]

Python 3 with numpy and pandas only.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent

# Smallest-pair collision time of the `paper` preset, `collision_time_min` of
# `drum config --preset paper` (also in every branch's resolved.toml). run.sh
# derives its t_c/20 and t_c/40 from the same number.
TC_PAPER = 3.0072408225959293e-7
# The plan of run.sh: seeds, dts as run.sh writes them into the file names,
# the wetting rotation and the last wet rotation.
PLANNED_SEEDS = [1, 2, 3]
# The t_c/40 set (`DTS=tc40 run.sh`, whether the coordination number has a
# plateau at t_c/20) is analysed with `--dts 1e-7 5e-8 2.5e-8 1.503620e-08
# 7.518102e-09` once all its seeds are in.
PLANNED_DTS = ["1e-7", "5e-8", "2.5e-8", f"{TC_PAPER / 20:.6e}"]
WET_START = 4
WET_END = 6
# Rotation period of the preset in steps at dt = 1e-7 s (drum's log), and the
# single-core speed the README's cost estimate assumes.
STEPS_PER_ROT_1E7 = 422064
NOMINAL_RATE = 8e6  # particle-steps per second on one core
N_PARTICLES = 5000

# (key, label, how it is reduced over the wet rows of one seed)
OBSERVABLES = [
    ("surface_angle_deg", "free-surface angle beta (deg)", "mean"),
    ("mean_speed_m_per_s", "mean speed <v> (m/s)", "mean"),
    ("coordination", "coordination z", "mean"),
    ("bridges_per_particle", "bridges per particle 2N_b/N", "mean"),
    ("accretions_per_rot", "accretions N+ per wet rotation", "rate"),
    ("erosions_per_rot", "erosions N- per wet rotation", "rate"),
    ("guard_scaled_fraction", "guard scaled fraction", "mean"),
    ("guard_min_scale", "guard smallest scale", "min"),
    # summary schema 4; under the uniform guard equal to the two above
    ("guard_springs_scaled_fraction", "guard: springs scaled fraction", "mean"),
    ("guard_min_spring_scale", "guard: smallest spring scale", "min"),
]
NAME_RE = re.compile(r"^summary_seed(\d+)_dt(.+)\.csv$")
K_SE = 2.0  # the tolerance: K_SE standard errors of the difference


def dt_label(dt: float) -> str:
    """A short label for a dt in seconds, with t_c/20 and t_c/40 named."""
    short = lambda x, p: re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{x:.{p}g}").replace("e+", "e")
    for k in (20, 40):
        if math.isclose(dt, TC_PAPER / k, rel_tol=1e-4):
            return f"{short(dt, 5)} (t_c/{k})"
    return short(dt, 3)


def dt_head(dt: float) -> str:
    """A table header for a dt column."""
    label = dt_label(dt)
    return f"dt = {label} s" if "(" not in label else "dt = " + label.replace(" (", " s (")


def fmt(x: float, se: float | None = None) -> str:
    if x is None or not np.isfinite(x):
        return "n/a"
    if se is None or not np.isfinite(se):
        return f"{x:.4g}"
    return f"{x:.4g} ± {se:.2g}"


def git_commit() -> str:
    try:
        c = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                           capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain",
                                "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return c + (" (working tree has uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (git unavailable)"


def log_rate(work: Path | None, seed: int, dt_str: str):
    """Particle count and the last average particle-steps/s of a branch's logs.

    drum's `progress:` lines give the average rate of the process so far, so
    the last one of each log is that process's rate. Returns (rate, note) or
    (None, reason)."""
    if work is None:
        return None, "no work directory"
    rates = []
    for name in (f"s{seed}_dt{dt_str}.log", f"s{seed}_dt{dt_str}.resume.log"):
        p = work / name
        if not p.is_file():
            continue
        last = None
        for line in p.read_text(errors="replace").splitlines():
            m = re.search(r"progress: .*?([0-9.]+e[+-]?\d+) particle-steps/s", line)
            if m:
                last = float(m.group(1))
        if last is not None:
            rates.append(last)
    if not rates:
        return None, "no progress lines"
    return float(np.mean(rates)), f"{len(rates)} log(s)"


def read_branch(path: Path, wet_end: float):
    """Per-seed values of one branch, or (None, reason) when it is unusable."""
    df = pd.read_csv(path)
    need = {"rotation", "rotation_since_wetting", "step", "time_s", "accretions", "erosions"}
    missing_cols = need - set(df.columns)
    if missing_cols:
        return None, f"columns missing: {sorted(missing_cols)}"
    rot = df["rotation"].to_numpy(float)
    nr = df["rotation_since_wetting"].to_numpy(float)
    at_wet = np.where((np.abs(rot - WET_START) < 0.01) & (nr == 0))[0]
    if len(at_wet) == 0:
        return None, f"no row at the wetting rotation {WET_START}"
    i0 = at_wet[-1]
    wet = df[(nr > 0) & (rot <= wet_end + 0.01)]
    if len(wet) == 0:
        return None, "no wet rows"
    last = wet.iloc[-1]
    if last["rotation"] < wet_end - 0.01:
        return None, f"incomplete: reaches rotation {last['rotation']:.3f} < {wet_end}"
    n_wet = float(last["rotation_since_wetting"])
    if abs(n_wet - round(n_wet)) < 0.01:  # 1.9999994 is two rotations
        n_wet = float(round(n_wet))
    out = {"wet_rotations": n_wet, "wet_rows": len(wet)}
    notes = []
    for key, _, how in OBSERVABLES:
        if how == "rate":
            col = key.replace("_per_rot", "")
            out[key] = (float(last[col]) - float(df.iloc[i0][col])) / n_wet
        elif key not in df.columns:
            out[key] = np.nan
            notes.append(f"no {key} column")
        else:
            v = wet[key].to_numpy(float)
            if not np.all(np.isfinite(v)):
                notes.append(f"{key} not finite in {int(np.sum(~np.isfinite(v)))} wet row(s)")
                v = v[np.isfinite(v)]
            out[key] = (float(np.min(v)) if how == "min" else float(np.mean(v))) if len(v) else np.nan
    # Cost: steps per wet rotation from consecutive wet rows (the dry rows
    # carried from the checkpoint may count steps of the old dt), falling back
    # to the interval from the wetting row when there is a single wet row.
    rows = pd.concat([df.iloc[[i0]], wet]) if len(wet) == 1 else wet
    dsteps = np.diff(rows["step"].to_numpy(float))
    drot = np.diff(rows["rotation"].to_numpy(float))
    dtime = np.diff(rows["time_s"].to_numpy(float))
    out["steps_per_rot"] = float(np.sum(dsteps) / np.sum(drot))
    out["dt_from_steps"] = float(np.sum(dtime) / np.sum(dsteps))
    return out, "; ".join(notes)


def stats(values):
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    n = len(v)
    if n == 0:
        return np.nan, np.nan, 0
    mean = float(np.mean(v))
    se = float(np.std(v, ddof=1) / math.sqrt(n)) if n >= 2 else np.nan
    return mean, se, n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="?", default=str(HERE / "results"),
                    help="directory of summary_seed<S>_dt<DT>.csv (default: %(default)s)")
    ap.add_argument("--work", default="/work/bg/conv",
                    help="run.sh's work directory, for the wall-clock rate in the branch logs "
                         "(optional; ignored when absent; default: %(default)s)")
    ap.add_argument("--out", default=None, help="where to write convergence.md/.csv (default: RESULTS)")
    ap.add_argument("--seeds", nargs="+", type=int, default=PLANNED_SEEDS, help="planned seeds")
    ap.add_argument("--dts", nargs="+", default=PLANNED_DTS, help="planned dts, as in the file names")
    ap.add_argument("--wet-end", type=float, default=WET_END, help="last wet rotation (default: %(default)s)")
    a = ap.parse_args(argv)

    results = Path(a.results)
    out_dir = Path(a.out) if a.out else results
    work = Path(a.work) if a.work and Path(a.work).is_dir() else None
    if not results.is_dir():
        print(f"error: no results directory {results}", file=sys.stderr)
        return 2

    # --- read every file present -------------------------------------------
    data = {}      # (seed, dt) -> per-seed values
    dt_str = {}    # dt -> the string in the file name
    problems = []  # (file, reason): present but not used
    notes = []     # (file, note): used, with a caveat
    for p in sorted(results.glob("summary_seed*_dt*.csv")):
        m = NAME_RE.match(p.name)
        if not m:
            continue
        seed = int(m.group(1))
        try:
            dt = float(m.group(2))
        except ValueError:
            problems.append((p.name, "dt in the file name is not a number"))
            continue
        # one dt per float value, whatever its spelling
        for known in dt_str:
            if math.isclose(known, dt, rel_tol=1e-4):
                dt = known
        dt_str.setdefault(dt, m.group(2))
        try:
            vals, note = read_branch(p, a.wet_end)
        except Exception as e:  # a damaged file is reported, not fatal
            vals, note = None, f"unreadable: {e}"
        if vals is None:
            problems.append((p.name, note))
            continue
        if not math.isclose(vals["dt_from_steps"], dt, rel_tol=1e-3):
            note = (note + "; " if note else "") + \
                f"dt from time_s/step is {vals['dt_from_steps']:.6g}, not {dt:.6g}"
        if note:
            notes.append((p.name, note))
        data[(seed, dt)] = vals

    planned = {}
    for s in a.dts:
        planned[float(s)] = s
    all_dts = sorted(set(planned) | {d for (_, d) in data}, reverse=True)
    # merge near-equal planned/present dts
    merged = []
    for d in all_dts:
        if not any(math.isclose(d, e, rel_tol=1e-4) for e in merged):
            merged.append(d)
    all_dts = merged
    canon = lambda d: next((e for e in all_dts if math.isclose(d, e, rel_tol=1e-4)), d)
    data = {(s, canon(d)): v for (s, d), v in data.items()}
    seeds_present = sorted({s for (s, _) in data})
    dts_present = sorted({d for (_, d) in data}, reverse=True)
    all_seeds = sorted(set(a.seeds) | set(seeds_present))
    missing = [(s, d) for s in all_seeds for d in all_dts if (s, d) not in data]

    # --- statistics ----------------------------------------------------------
    rows = []
    summary = {}  # (key, dt) -> (mean, se, n, seeds)
    for key, label, _ in OBSERVABLES:
        for d in dts_present:
            seeds = [s for s in seeds_present if (s, d) in data and np.isfinite(data[(s, d)][key])]
            mean, se, n = stats([data[(s, d)][key] for s in seeds])
            summary[(key, d)] = (mean, se, n, seeds)
    finest = dts_present[-1] if dts_present else None
    planned_finest = min(all_dts) if all_dts else None

    verdict = {}   # key -> text
    compare = {}   # (key, dt) -> (delta, tol, within or None)
    for key, label, _ in OBSERVABLES:
        if finest is None:
            verdict[key] = "no data"
            continue
        mf, sef, nf, _ = summary[(key, finest)]
        for d in dts_present[:-1]:
            m, se, n, _ = summary[(key, d)]
            delta = m - mf if np.isfinite(m) and np.isfinite(mf) else np.nan
            if np.isfinite(se) and np.isfinite(sef):
                tol = K_SE * math.hypot(se, sef)
                within = bool(abs(delta) <= tol * (1 + 1e-12) + 1e-300)
            else:
                tol, within = np.nan, None
            compare[(key, d)] = (delta, tol, within)
        # walk from the finest towards the coarsest: the largest dt such that it
        # and every finer dt are within tolerance of the finest
        best, stop = finest, None
        for d in reversed(dts_present[:-1]):
            w = compare[(key, d)][2]
            if w is True:
                best = d
            else:
                stop = (d, w)
                break
        if len(dts_present) < 2:
            text = "undetermined: a single dt"
        elif best == finest and stop is not None and stop[1] is None:
            text = f"undetermined: {dt_label(stop[0])} vs the finest needs ≥ 2 seeds at both"
        elif best == finest:
            text = f"none coarser than the finest {dt_label(finest)}"
        else:
            text = dt_label(best)
            if stop is not None and stop[1] is None:
                text += f" (coarser {dt_label(stop[0])} undetermined: < 2 seeds)"
        if stop is not None:
            later = [d for d in dts_present[:-1] if d > stop[0] and compare[(key, d)][2] is True]
            if later and stop[1] is False:
                text += f"; coarser {', '.join(dt_label(d) for d in later)} within again (non-monotone)"
        verdict[key] = text
        for d in dts_present:
            m, se, n, seeds = summary[(key, d)]
            delta, tol, within = compare.get((key, d), (0.0 if d == finest else np.nan, np.nan, None))
            rows.append({
                "observable": key, "dt_s": d, "dt_in_file_name": dt_str.get(d, ""),
                "dt_over_tc": d / TC_PAPER, "n_seeds": n,
                "seeds": " ".join(map(str, seeds)), "mean": m, "std_err": se,
                "values_by_seed": " ".join(f"{s}:{data[(s, d)][key]:.10g}" for s in seeds),
                "delta_vs_finest": delta, "tolerance_2se": tol,
                "within_tolerance": "" if within is None else within,
                "finest_dt_s": finest, "largest_converged_dt": verdict[key] if d == finest else "",
            })

    # cost
    cost_rows = []
    for d in all_dts:
        expected = STEPS_PER_ROT_1E7 * 1e-7 / d
        seeds = [s for s in seeds_present if (s, d) in data]
        meas = [data[(s, d)]["steps_per_rot"] for s in seeds]
        rates = []
        for s in seeds:
            r, _ = log_rate(work, s, dt_str.get(d, planned.get(d, "")))
            if r is not None:
                rates.append(r)
        rate = float(np.mean(rates)) if rates else np.nan
        spr = float(np.mean(meas)) if meas else np.nan
        cost_rows.append({
            "dt": d, "n": len(seeds), "expected": expected, "measured": spr,
            "nominal_s": expected * N_PARTICLES / NOMINAL_RATE,
            "rate": rate, "n_rates": len(rates),
            "measured_s": spr * N_PARTICLES / rate if np.isfinite(rate) else np.nan,
        })
        rows.append({
            "observable": "steps_per_wet_rotation", "dt_s": d,
            "dt_in_file_name": dt_str.get(d, planned.get(d, "")), "dt_over_tc": d / TC_PAPER,
            "n_seeds": len(seeds), "seeds": " ".join(map(str, seeds)), "mean": spr,
            "std_err": np.nan,
            "values_by_seed": " ".join(f"{s}:{data[(s, d)]['steps_per_rot']:.10g}" for s in seeds),
            "delta_vs_finest": np.nan, "tolerance_2se": np.nan, "within_tolerance": "",
            "finest_dt_s": finest, "largest_converged_dt": "",
        })
        rows.append({
            "observable": "wall_s_per_wet_rotation_from_logs", "dt_s": d,
            "dt_in_file_name": dt_str.get(d, planned.get(d, "")), "dt_over_tc": d / TC_PAPER,
            "n_seeds": len(rates), "seeds": "", "mean": cost_rows[-1]["measured_s"],
            "std_err": np.nan, "values_by_seed": "", "delta_vs_finest": np.nan,
            "tolerance_2se": np.nan, "within_tolerance": "", "finest_dt_s": finest,
            "largest_converged_dt": "",
        })

    # --- report ----------------------------------------------------------------
    L = []
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    L.append("# Time-step convergence of the `paper` preset")
    L.append("")
    L.append(f"- date: {now}")
    L.append(f"- commit: {git_commit()}")
    L.append(f"- results: `{results}`")
    L.append(f"- seeds present: {', '.join(map(str, seeds_present)) or 'none'} "
             f"(planned {', '.join(map(str, a.seeds))})")
    L.append(f"- dts present (s): {', '.join(dt_label(d) for d in dts_present) or 'none'} "
             f"(planned {', '.join(dt_label(float(s)) for s in a.dts)}); t_c = {TC_PAPER:.5g} s")
    L.append(f"- wet rotations: {WET_START} -> {a.wet_end:g} (rows with rotation_since_wetting > 0); "
             "beta, <v>, z, 2N_b/N and the guard's scaled fraction are means over those rows, the "
             "guard's smallest scale their minimum, N+ and N- the increase of the cumulative counts "
             "from the wetting row to the last row divided by the wet rotations")
    L.append("")
    L.append("## Missing points")
    L.append("")
    if missing:
        for s, d in missing:
            name = f"summary_seed{s}_dt{dt_str.get(d, planned.get(d, '?'))}.csv"
            why = next((w for pn, w in problems if pn == name), None)
            L.append(f"- seed {s}, dt {dt_label(d)}: " +
                     (f"`{name}` present but not used ({why})" if why else f"no `{name}`"))
    else:
        L.append("- none: every planned seed and dt is present")
    listed = {f"summary_seed{s}_dt{dt_str.get(d, planned.get(d, '?'))}.csv" for s, d in missing}
    for pn, why in problems:
        if pn not in listed:
            L.append(f"- `{pn}` not used: {why}")
    for pn, why in notes:
        L.append(f"- `{pn}` used, note: {why}")
    if finest is not None and planned_finest is not None and not math.isclose(finest, planned_finest, rel_tol=1e-4):
        L.append(f"- the finest dt present is {dt_label(finest)}; the planned finest {dt_label(planned_finest)} "
                 "is missing, so the comparison below is against a coarser reference")
    L.append("")

    L.append("## Observables: mean ± seed-to-seed standard error (number of seeds)")
    L.append("")
    if not dts_present:
        L.append("No usable results.")
    else:
        head = "| observable | " + " | ".join(dt_head(d) for d in dts_present) + \
               " | largest dt within 2 SE of the finest |"
        L.append(head)
        L.append("|---" * (len(dts_present) + 2) + "|")
        for key, label, _ in OBSERVABLES:
            cells = []
            for d in dts_present:
                m, se, n, _ = summary[(key, d)]
                if n == 0:
                    cells.append("n/a (0 seeds)")
                elif n < 2:
                    cells.append(f"{fmt(m)} (1 seed, no error)")
                else:
                    cells.append(f"{fmt(m, se)} ({n})")
            L.append(f"| {label} | " + " | ".join(cells) + f" | {verdict[key]} |")
        L.append("")
        L.append(f"Standard error: sample standard deviation over seeds (ddof = 1) / sqrt(n); "
                 f"none with fewer than 2 seeds. Criterion: |mean(dt) - mean(finest)| <= "
                 f"{K_SE:g} sqrt(SE(dt)^2 + SE(finest)^2); the largest dt reported is the coarsest "
                 "one that passes together with every finer dt.")
        L.append("")
        if len(dts_present) > 1:
            L.append(f"## Difference to the finest dt ({dt_label(finest)} s) and tolerance")
            L.append("")
            L.append("| observable | " + " | ".join(dt_head(d) for d in dts_present[:-1]) + " |")
            L.append("|---" * len(dts_present) + "|")
            for key, label, _ in OBSERVABLES:
                cells = []
                for d in dts_present[:-1]:
                    delta, tol, within = compare[(key, d)]
                    if within is None:
                        cells.append(f"{fmt(delta)} (no error: < 2 seeds)")
                    else:
                        cells.append(f"{fmt(delta)} vs ± {fmt(tol)}: {'within' if within else 'OUTSIDE'}")
                L.append(f"| {label} | " + " | ".join(cells) + " |")
            L.append("")
        L.append("## Per-seed values")
        L.append("")
        L.append("| observable | dt (s) | " + " | ".join(f"seed {s}" for s in seeds_present) + " |")
        L.append("|---|---" + "|---" * len(seeds_present) + "|")
        for key, label, _ in OBSERVABLES:
            for d in dts_present:
                cells = [fmt(data[(s, d)][key]) if (s, d) in data else "missing" for s in seeds_present]
                L.append(f"| {label} | {dt_label(d)} | " + " | ".join(cells) + " |")
        L.append("")

    L.append("## Cost per wet rotation")
    L.append("")
    L.append(f"| dt (s) | t_c/dt | steps per rotation, expected | measured (seeds) | "
             f"CPU time at {NOMINAL_RATE:.0e} particle-steps/s | same, per branch ({a.wet_end - WET_START:g} wet rotations) | "
             "measured rate (logs) | wall-clock per wet rotation from it |")
    L.append("|---|---|---|---|---|---|---|---|")
    for c in cost_rows:
        meas = f"{c['measured']:.0f} ({c['n']})" if c["n"] else "not run yet"
        rate = f"{c['rate']:.3g} particle-steps/s ({c['n_rates']})" if np.isfinite(c["rate"]) else "n/a"
        wall = f"{c['measured_s'] / 60:.1f} min" if np.isfinite(c["measured_s"]) else "n/a"
        L.append(f"| {dt_label(c['dt'])} | {TC_PAPER / c['dt']:.2f} | {c['expected']:.0f} | {meas} | "
                 f"{c['nominal_s'] / 60:.1f} min | {c['nominal_s'] * (a.wet_end - WET_START) / 60:.1f} min | {rate} | {wall} |")
    L.append("")
    L.append(f"Expected steps: {STEPS_PER_ROT_1E7} x 1e-7 s / dt (the drum period 4.22064e-2 s over dt); "
             f"measured: from the step column of the wet rows. CPU time: steps x {N_PARTICLES} particles "
             f"/ {NOMINAL_RATE:.0e} particle-steps/s (one core). The measured rate is the last average "
             "`progress:` rate in the branch's log under the work directory (a shared, busy machine "
             "gives a lower one).")
    report = "\n".join(L) + "\n"

    print(report, end="")
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "convergence.md").write_text(report)
    pd.DataFrame(rows).to_csv(out_dir / "convergence.csv", index=False)
    print(f"\nwrote {out_dir / 'convergence.md'} and {out_dir / 'convergence.csv'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
