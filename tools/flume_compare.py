#!/usr/bin/env python3
"""Several flume runs side by side: the wall force in the numbers of tools/flume_force.py, and the cost.

  /usr/bin/python3 tools/flume_compare.py LABEL=DIR|LABEL=CSV ... [--window 0.25] [--until T] [--csv F] [--png F]

For every run: the first time the force passes 1 N, the peak of the force smoothed over --smooth s
and its time, the largest --window s mean, the plateau (mean over the last --plateau-window s of the
run), the steps and the wall time of its steps (steps.csv; a step more than 3 times the median of
its 10 neighbours, a run paused for other work, counts as that median), then the mean force per
--window s window, one column a run. --until cuts every run at T s, so that a run still in progress
compares with finished ones over the same time. Made for the time-step and resolution studies of
docs/validation.md. In place of a run directory, a flume_force_*.csv of docs/bench holding one run's
series (tools/flume_force.py --csv, tools/flume_sweep.py) stands for a run whose directory is gone (a file of
several runs, as flume_force_3d_dx20.csv, with --angle and --model to pick one); its cost columns are
then empty.
"""
import argparse
import csv
import os
import statistics
import sys
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from flume_case import flume_geometry, wall_force  # noqa: E402
from flume_sweep import analyse_series, first_above, runs_from_csv, save_force_plot, smooth, window_means  # noqa: E402
from gisph_h5 import options_of  # noqa: E402


def step_cost(directory, until):
    """Steps to `until` and their wall time [h], paused steps counted at their neighbours' median."""
    with open(os.path.join(directory, "steps.csv")) as f:
        rows = [r for r in csv.DictReader(f) if float(r["time"]) <= until + 1e-9]
    wall = [float(r["wall_seconds"]) for r in rows]
    total = 0.0
    for k, w in enumerate(wall):
        around = wall[max(0, k - 5):k] + wall[k + 1:k + 6]
        median = statistics.median(around) if around else w
        total += median if w > 3 * median else w
    return len(rows), total / 3600.0


def load_run(source, angle=None, model=None):
    """(t, force, model, angle, dim, dx, directory or None) of a run directory or of a force csv's run,
    picked by angle and model where the csv holds several."""
    if source.endswith(".csv"):
        runs = {k: v for k, v in runs_from_csv([source]).items()
                if (angle is None or k[0] == angle) and (model is None or k[1] == model)}
        if len(runs) != 1:
            raise SystemExit(f"{source}: {len(runs)} runs (angle, model) match --angle {angle} --model {model}; "
                             "one must")
        ((angle, model), (dim, dx, t, force)), = runs.items()
        return t, force, model, angle, dim, dx, None
    import h5py

    with h5py.File(os.path.join(source, "fields.h5"), "r") as f:
        geom = flume_geometry(options_of(f))
    t, force = wall_force(source, geom)
    return t, force, geom["rheology"], geom["angle"], geom["dim"], geom["dx"], source


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="LABEL=DIR")
    ap.add_argument("--window", type=float, default=0.25, help="width of the mean-force windows [s]")
    ap.add_argument("--until", type=float, default=None, help="compare up to this time [s] (default: all)")
    ap.add_argument("--smooth", type=float, default=0.01, help="moving-average window of the peak [s]")
    ap.add_argument("--plateau-window", type=float, default=0.5, help="the plateau is the mean over the last [s]")
    ap.add_argument("--angle", type=float, help="the run of a many-run csv source: its angle [deg]")
    ap.add_argument("--model", help="the run of a many-run csv source: its model (mu_i, mc_bingham)")
    ap.add_argument("--csv", help="write the windows here (one row a window, one column a run)")
    ap.add_argument("--png", help="the forces smoothed over --smooth s, one curve a run")
    a = ap.parse_args()

    settings = SimpleNamespace(smooth=a.smooth, plateau_window=a.plateau_window, distinct=1.25)
    series = []
    for item in a.runs:
        label, sep, source = item.partition("=")
        if not sep:
            ap.error(f"{item}: give LABEL=DIR or LABEL=CSV")
        t, force, model, angle, dim, dx, directory = load_run(source, a.angle, a.model)
        if a.until is not None:
            keep = t <= a.until + 1e-9
            t, force = t[keep], force[keep]
        if t.size == 0:
            ap.error(f"{source}: no force series (up to --until)")
        row, _ = analyse_series(t, force, model, angle, dim, dx, settings)
        steps, hours = step_cost(directory, t[-1]) if directory else (None, None)
        series.append((label, t, force, row, steps, hours))
    end = min(s[1][-1] for s in series)
    whole = np.floor(end / a.window + 1e-9) * a.window  # the table's windows end by `end`
    print(f"{'run':>14} {'to t [s]':>8} {'> 1 N at':>8} {'peak [N] (t)':>15} {'max ' + f'{a.window:g} s':>10} "
          f"{'plateau':>8} {'steps':>6} {'wall [h]':>8}")
    for label, t, force, row, steps, hours in series:
        first = first_above(t, force)
        means = [m for _, _, m in window_means(t, force, a.window) if not np.isnan(m)]
        print(f"{label:>14} {t[-1]:8.3f} {'-' if first is None else f'{first:.3f}':>8} {row['peak_N']:7.0f} "
              f"({row['t_peak']:.3f}) {max(means, default=0.0):10.1f} {row['plateau_N']:8.1f} "
              f"{'-' if steps is None else steps:>6} {'-' if hours is None else f'{hours:.3f}':>8}")
    print(f"mean force per {a.window:g} s window [N], up to {end:.3f} s:")
    print(f"{'window [s]':>12} " + " ".join(f"{s[0]:>14}" for s in series))
    columns = [window_means(t, force, a.window, whole) for _, t, force, *_ in series]
    table = [(lo, hi, [c[k][2] for c in columns]) for k, (lo, hi, _) in enumerate(columns[0])]
    for lo, hi, values in table:
        print(f"{lo:5.2f}-{hi:5.2f} " + " ".join(f"{v:14.1f}" for v in values))
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_from", "t_to"] + [s[0] for s in series])
            for lo, hi, values in table:
                w.writerow([f"{lo:g}", f"{hi:g}"] + [f"{v:.2f}" for v in values])
        print(f"wrote {a.csv}")
    if a.png:
        curves = [(t, smooth(t, force, a.smooth), dict(lw=1.0, label=label)) for label, t, force, *_ in series]
        save_force_plot(a.png, curves, f"force on the wall [N], smoothed over {a.smooth:g} s")


if __name__ == "__main__":
    main()
