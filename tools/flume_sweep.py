#!/usr/bin/env python3
"""Flume sweep (issue 5 item 5): runs the flume at every angle with mu(I) and Mohr-Coulomb Bingham, then
tabulates the impact force on the end wall against what is known of the experiment and the seed.

  /usr/bin/python3 tools/flume_sweep.py --dim 2 --dx 0.005 --t-end 3 --ranks 2 --tag 2d_dx5
  /usr/bin/python3 tools/flume_sweep.py --dim 3 --dx 0.01 --angles 45,65 --no-run --tag 3d_dx10
  /usr/bin/python3 tools/flume_sweep.py --from-csv docs/bench/flume_force_3d_dx10_60_mu_i.csv,... --tag T --png F

Runs input/moriguchi_<dim>d.opts (mu_i) and input/moriguchi_<dim>d_mc_bingham.opts with -flume_angle,
-dx, -t_end into <out>/<dim>d_<model>_<angle>_dx<mm> (source tools/mpi_env.sh first); a run whose
steps.csv already reaches -t_end is not repeated (--force repeats it), --no-run only analyses, and
--resume continues an incomplete run from its checkpoint.h5 (a 3D run stopped between sessions). A run
that stops early (the solver's error) is kept and marked with the time it reached; each run's output
is in <dir>/run.log. --from-csv analyses and plots force series written by earlier sweeps (runs whose
directories are gone) instead of run directories. Writes to --csv-dir:
  flume_force_<tag>.csv   angle,model,dim,dx,time,force_N: the probe every step, N over the full width
                          (2D: N/m times -flume_width, tools/flume_case.py)
  flume_peaks_<tag>.csv   per angle and model: peak force and its time, the plateau (mean over the last
                          --plateau-window s), peak / plateau and whether the peak is distinct
  flume_ratio_<tag>.csv   mc_bingham / mu_i peak per angle against the seed's 0.78, 0.70, 0.74
and, with --png, the force-time curves (smoothed as the peaks are). The peak is taken from the force smoothed by a centred moving
average over --smooth s (the raw per-step probe carries SPH pressure noise; the raw peak is also in the
table). "Distinct peak": peak / plateau > --distinct (1.25 by default); the experiment at 45 and 50
deg: "rises to about 200 N and stays, no distinct peak" (shared/validation/moriguchi2009.md).
"""
import argparse
import csv
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from flume_case import flume_geometry, wall_force  # noqa: E402
from gisph_h5 import options_of  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Okano et al. (the seed), Table 2: error of the simulated peak force against the experiment [%]
SEED_ERROR = {"mu_i": {45: 0.6, 50: 5.9, 55: 0.8, 60: -6.3, 65: -3.8},
              "mc_bingham": {55: -21.1, 60: -34.5, 65: -29.0}}
PLATEAU_N = 200.0  # the experiment at 45 and 50 deg
SERIES_FIELDS = ("angle", "model", "dim", "dx", "time", "force_N")  # the columns of flume_force_<tag>.csv


def seed_ratio(angle):
    """The seed's Bingham / mu(I) peak ratio: (1 + e_B) / (1 + e_mu) (0.78, 0.70, 0.74 at 55, 60, 65)."""
    if angle not in SEED_ERROR["mc_bingham"]:
        return float("nan")
    return (1 + SEED_ERROR["mc_bingham"][angle] / 100) / (1 + SEED_ERROR["mu_i"][angle] / 100)


def run_dir(out, dim, model, angle, dx):
    return os.path.join(out, f"{dim}d_{model}_{angle:g}_dx{1000 * dx:g}")


def reached(d):
    """Last time of steps.csv (0 if the run has not started)."""
    path = os.path.join(d, "steps.csv")
    if not os.path.exists(path):
        return 0.0
    t = np.genfromtxt(path, delimiter=",", names=True)["time"]
    return float(np.atleast_1d(t)[-1]) if np.size(t) else 0.0


def run(a, dim, model, angle):
    d = run_dir(a.out, dim, model, angle, a.dx)
    if reached(d) >= a.t_end - 1e-9 and not a.force:
        return d, 0
    case = os.path.join(ROOT, "input", f"moriguchi_{dim}d{'_mc_bingham' if model == 'mc_bingham' else ''}.opts")
    cmd = ["mpirun", "-n", str(a.ranks), a.binary, "-options_file", case,
           "-flume_angle", f"{angle:g}", "-dx", repr(a.dx), "-t_end", repr(a.t_end), "-output_dir", d,
           "-log_interval", "500", *a.extra.split()]
    checkpoint = os.path.join(d, "checkpoint.h5")
    resuming = a.resume and os.path.exists(checkpoint) and not a.force
    if resuming:  # continues the run's own output (docs/output.md, "Restart")
        cmd += ["-restart", checkpoint]
    print(" ".join(cmd), flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "run.log"), "a" if resuming else "w") as log:
        log.write(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        # the solver's own one-line reason, not mpirun's banner
        ours = [line for line in (proc.stdout + proc.stderr).splitlines()
                if line.strip() and not line.startswith(("-", "mpirun", "  Process", "  Exit", "the job", "Primary"))]
        reason = next((line for line in ours if "rror" in line or "stop" in line), ours[-1] if ours else "")
        print(f"  stopped ({proc.returncode}) at t = {reached(d):.3f} s: {reason.strip()[:300]} (log: {d}/run.log)",
              flush=True)
    return d, proc.returncode


def smooth(t, f, window):
    """Centred moving average over `window` seconds (probe rows are per step, dt varies)."""
    if window <= 0 or len(t) < 3:
        return f
    c = np.concatenate([[0.0], np.cumsum(f[1:] * np.diff(t))])  # integral of f
    lo, hi = np.maximum(t - window / 2, t[0]), np.minimum(t + window / 2, t[-1])
    width = hi - lo
    out = (np.interp(hi, t, c) - np.interp(lo, t, c)) / np.where(width > 0, width, 1.0)
    return np.where(width > 0, out, f)


def first_above(t, force, level=1.0):
    """The first time the force exceeds `level` [N] (None: never). 1 N is the first load of
    docs/validation.md's tables: the wall carries a few millinewtons for some steps before the front."""
    above = np.flatnonzero(force > level)
    return float(t[above[0]]) if above.size else None


def window_means(t, force, width, end=None):
    """(lo, hi, mean force) of the windows (lo, lo + width] that start before `end` (default: the last
    time of the series); the mean is NaN where a window holds no step."""
    end = t[-1] if end is None else end
    out = []
    for lo in np.arange(0.0, end - 1e-9, width):
        sel = (t > lo) & (t <= lo + width)
        out.append((float(lo), float(lo + width), float(np.mean(force[sel])) if sel.any() else float("nan")))
    return out


def analyse(d, model, angle, a):
    import h5py

    with h5py.File(os.path.join(d, "fields.h5"), "r") as f:
        geom = flume_geometry(options_of(f))
    t, force = wall_force(d, geom)
    return analyse_series(t, force, model, angle, geom["dim"], geom["dx"], a)


def analyse_series(t, force, model, angle, dim, dx, a):
    """The peak table's row and the series rows of one run's probe force."""
    fs = smooth(t, force, a.smooth)
    k = int(np.argmax(fs))
    t_end = float(t[-1])
    late = t >= t_end - a.plateau_window
    plateau = float(np.mean(force[late]))
    row = {"angle": angle, "model": model, "dim": dim, "dx": dx, "t_reached": t_end,
           "peak_N": float(fs[k]), "t_peak": float(t[k]), "raw_peak_N": float(force.max()),
           "plateau_N": plateau, "peak_over_plateau": float(fs[k]) / plateau if plateau > 0 else float("nan")}
    # a peak inside the plateau window is the force still rising at the end, not an impact peak
    row["distinct_peak"] = (bool(row["peak_over_plateau"] > a.distinct and t[k] < t_end - a.plateau_window)
                            if plateau > 0 else "")
    return row, [(angle, model, dim, dx, float(ti), float(fi)) for ti, fi in zip(t, force)]


def angle_value(text):
    """An angle as the tables print it: 45, not 45.0."""
    angle = float(text)
    return int(angle) if angle.is_integer() else angle


def runs_from_csv(paths):
    """(angle, model) -> (dim, dx, t, force) from flume_force_<tag>.csv files (runs no longer on disk)."""
    runs = {}
    for path in paths:
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                key = (angle_value(r["angle"]), r["model"])
                if key not in runs:
                    runs[key] = (int(r["dim"]), float(r["dx"]), [], [])
                elif runs[key][:2] != (int(r["dim"]), float(r["dx"])):
                    raise SystemExit(f"{path}: {key} appears at two resolutions")
                runs[key][2].append(float(r["time"]))
                runs[key][3].append(float(r["force_N"]))
    return {k: (dim, dx, np.array(t), np.array(f)) for k, (dim, dx, t, f) in runs.items()}


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2)
    ap.add_argument("--dx", type=float, default=0.01, help="[m]")
    ap.add_argument("--angles", default="45,50,55,60,65", help="[deg]")
    ap.add_argument("--models", default="mu_i,mc_bingham")
    ap.add_argument("--t-end", type=float, default=3.0, help="[s]")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "output", "flume_sweep"))
    ap.add_argument("--binary", default=os.path.join(ROOT, "build", "granular_isph"),
                    help="the solver (a copy keeps a long sweep safe from rebuilds of build/)")
    ap.add_argument("--extra", default="", help="further options for every run, one string")
    ap.add_argument("--no-run", action="store_true", help="only analyse existing runs")
    ap.add_argument("--force", action="store_true", help="repeat runs that are complete")
    ap.add_argument("--smooth", type=float, default=0.01, help="moving-average window of the peak [s]")
    ap.add_argument("--plateau-window", type=float, default=0.5, help="the plateau is the mean over the last [s]")
    ap.add_argument("--distinct", type=float, default=1.25, help="peak / plateau above this = a distinct peak")
    ap.add_argument("--tag", default=None, help="suffix of the csv names (default <dim>d_dx<mm>)")
    ap.add_argument("--resume", action="store_true",
                    help="continue an incomplete run from its checkpoint.h5 (3D runs go in chunks: the case files "
                         "write one every 0.5 s)")
    ap.add_argument("--csv-dir", default=os.path.join(ROOT, "docs", "bench"))
    ap.add_argument("--png", help="force-time plot")
    ap.add_argument("--from-csv", help="comma-separated flume_force_*.csv files: analyse and plot these series "
                                       "instead of run directories (implies --no-run)")
    a = ap.parse_args()
    from_csv = runs_from_csv(a.from_csv.split(",")) if a.from_csv else None
    tag = a.tag or f"{a.dim}d_dx{1000 * a.dx:g}"
    angles = [angle_value(x) for x in a.angles.split(",")]
    models = a.models.split(",")
    peaks, series = [], []
    for model in models:
        for angle in angles:
            if from_csv is not None:
                if (angle, model) not in from_csv:
                    print(f"no series for {angle} deg {model} in --from-csv")
                    continue
                dim, dx, t, force = from_csv[(angle, model)]
                row, s = analyse_series(t, force, model, angle, dim, dx, a)
            else:
                d = run_dir(a.out, a.dim, model, angle, a.dx)
                if not a.no_run:
                    d, _ = run(a, a.dim, model, angle)
                if not os.path.exists(os.path.join(d, "probes", "flume_wall.csv")):
                    print(f"no run in {d}")
                    continue
                row, s = analyse(d, model, angle, a)
            row["complete"] = row["t_reached"] >= a.t_end - 1e-6  # a stopped run's "peak" may be its blow-up
            peaks.append(row)
            series += s
    if not peaks:
        return 1
    os.makedirs(a.csv_dir, exist_ok=True)
    write_csv(os.path.join(a.csv_dir, f"flume_force_{tag}.csv"),
              [dict(zip(SERIES_FIELDS, s)) for s in series])
    write_csv(os.path.join(a.csv_dir, f"flume_peaks_{tag}.csv"), peaks)
    print(f"{'angle':>5} {'model':>10} {'reached':>8} {'peak [N]':>9} {'t_peak':>7} {'plateau':>8} {'peak/plat':>9} distinct")
    for r in peaks:
        print(f"{r['angle']:>5} {r['model']:>10} {r['t_reached']:8.3f} {r['peak_N']:9.1f} {r['t_peak']:7.3f} "
              f"{r['plateau_N']:8.1f} {r['peak_over_plateau']:9.2f} {r['distinct_peak']}"
              f"{'' if r['complete'] else '  (stopped early)'}")
    by = {(r["angle"], r["model"]): r for r in peaks}
    ratios = []
    for angle in angles:
        if (angle, "mu_i") in by and (angle, "mc_bingham") in by:
            ratio = by[(angle, "mc_bingham")]["peak_N"] / by[(angle, "mu_i")]["peak_N"]
            ratios.append({"angle": angle, "ratio_mc_bingham_over_mu_i": ratio, "seed_ratio": seed_ratio(angle),
                           "difference": ratio - seed_ratio(angle)})
    if ratios:
        write_csv(os.path.join(a.csv_dir, f"flume_ratio_{tag}.csv"), ratios)
        for r in ratios:
            print(f"angle {r['angle']}: mc_bingham / mu_i peak {r['ratio_mc_bingham_over_mu_i']:.3f}, "
                  f"seed {r['seed_ratio']:.3f}")
    for angle in (45, 50):
        r = by.get((angle, "mu_i"))
        if r:
            print(f"angle {angle} mu_i: plateau {r['plateau_N']:.1f} N vs about {PLATEAU_N:.0f} N "
                  f"({100 * (r['plateau_N'] / PLATEAU_N - 1):+.1f} %), distinct peak: {r['distinct_peak']} "
                  "(experiment: none)")
    if a.png:
        plot(a.png, series, models, angles, tag, a.smooth)
    return 0


def save_force_plot(png, curves, ylabel, title=None):
    """One force-time plot with the experiment's 45-50 deg level: curves = [(t, force, plot kwargs)]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for t, force, style in curves:
        ax.plot(t, force, **style)
    ax.axhline(PLATEAU_N, ls="--", color="k", lw=0.8, label="experiment at 45-50 deg: about 200 N")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")


def plot(png, series, models, angles, tag, window):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(models), figsize=(6 * len(models), 3.5), squeeze=False, sharey=True)
    data = np.array([(s[0], s[4], s[5]) for s in series], dtype=float)
    model_of = np.array([s[1] for s in series])
    for ax, model in zip(axes[0], models):
        for n, angle in enumerate(angles):
            sel = (model_of == model) & (data[:, 0] == angle)
            if np.any(sel):  # the force the peaks are read from: single-step spikes would set the scale
                ax.plot(data[sel, 1], smooth(data[sel, 1], data[sel, 2], window), lw=0.8, color=f"C{n}",
                        label=f"{angle} deg")  # one colour per angle in every panel
        ax.axhline(PLATEAU_N, color="0.5", ls=":", lw=0.8)
        ax.set_title(f"{model} ({tag}), {1000 * window:g} ms moving average", fontsize=9)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("force on the end wall [N]")
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    print(f"wrote {png}")


if __name__ == "__main__":
    sys.exit(main())
