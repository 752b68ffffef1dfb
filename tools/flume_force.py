#!/usr/bin/env python3
"""The force of one flume run on its end wall, in a few numbers (the README's main job, issue 5).

  /usr/bin/python3 tools/flume_force.py output/default [--png force.png] [--csv series.csv]

Prints the time the sand first loads the wall, the peak of the force smoothed over --smooth s (and
the raw per-step maximum), the plateau (mean over the last --plateau-window s), whether the peak is
distinct (peak / plateau > 1.25), and the mean force in windows of --window s: over the flume's full
width (2D: the probe's N/m times -flume_width, tools/flume_case.py), the numbers to hold against the
experiment (at 45 and 50 deg: "rises to about 200 N and stays, no distinct peak"). The same analysis
as one row of tools/flume_sweep.py. --csv writes the probe's series in the columns of flume_sweep.py's
flume_force_<tag>.csv, which tools/flume_compare.py and flume_sweep.py --from-csv read: a long run's
curve kept in docs/bench outlives its run directory.
"""
import argparse
import os
import sys
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from flume_case import flume_geometry, wall_force  # noqa: E402
from flume_sweep import (PLATEAU_N, SERIES_FIELDS, analyse, angle_value, first_above, save_force_plot,  # noqa: E402
                         smooth, window_means, write_csv)
from gisph_h5 import options_of  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output_dir")
    ap.add_argument("--smooth", type=float, default=0.01, help="moving-average window of the peak [s]")
    ap.add_argument("--plateau-window", type=float, default=0.5, help="the plateau is the mean over the last [s]")
    ap.add_argument("--distinct", type=float, default=1.25, help="peak / plateau above this = a distinct peak")
    ap.add_argument("--window", type=float, default=0.25, help="width of the mean-force windows [s]")
    ap.add_argument("--png", help="force-time plot")
    ap.add_argument("--csv", help="write the force series here (angle,model,dim,dx,time,force_N)")
    a = ap.parse_args()
    import h5py

    with h5py.File(os.path.join(a.output_dir, "fields.h5"), "r") as f:
        geom = flume_geometry(options_of(f))
    t, force = wall_force(a.output_dir, geom)
    settings = SimpleNamespace(smooth=a.smooth, plateau_window=a.plateau_window, distinct=a.distinct)
    row, series = analyse(a.output_dir, geom["rheology"], angle_value(geom["angle"]), settings)
    loaded = np.flatnonzero(force > 0)
    print(f"{geom['dim']}D flume at {geom['angle']:g} deg, {geom['rheology']}, dx {geom['dx']:g} m, "
          f"run to t = {row['t_reached']:.3f} s; force over the {geom['width']:g} m width")
    print(f"  sand first loads the wall at t = {t[loaded[0]]:.3f} s" if loaded.size else "  the wall is never loaded")
    first = first_above(t, force)
    if first is not None:
        print(f"  force first above 1 N at t = {first:.3f} s")
    print(f"  peak {row['peak_N']:.0f} N at t = {row['t_peak']:.3f} s (smoothed over {a.smooth:g} s; "
          f"raw per-step maximum {row['raw_peak_N']:.0f} N)")
    print(f"  plateau (mean over the last {a.plateau_window:g} s) {row['plateau_N']:.0f} N; peak / plateau "
          f"{row['peak_over_plateau']:.2f}: {'a distinct' if row['distinct_peak'] else 'no distinct'} peak "
          f"(the experiment at 45 and 50 deg: about {PLATEAU_N:.0f} N, no distinct peak)")
    print(f"  mean force per {a.window:g} s window [N]:")
    for lo, hi, mean in window_means(t, force, a.window):
        if not np.isnan(mean):
            print(f"    {lo:5.2f}-{hi:5.2f} s  {mean:7.1f}")
    if a.csv:
        write_csv(a.csv, [dict(zip(SERIES_FIELDS, s)) for s in series])
    if a.png:
        curves = [(t, force, dict(lw=0.4, color="0.7", label="per step")),
                  (t, smooth(t, force, a.smooth), dict(lw=1.2, label=f"smoothed over {a.smooth:g} s"))]
        title = f"{geom['dim']}D flume {geom['angle']:g} deg, {geom['rheology']}, dx {geom['dx']:g} m"
        save_force_plot(a.png, curves, "force on the wall [N]", title)


if __name__ == "__main__":
    main()
