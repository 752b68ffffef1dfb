#!/usr/bin/env python3
"""Slope of the deposit behind the flume's end wall and its drift after the flow stops (issue 5 item 6).

  /usr/bin/python3 tools/flume_deposit.py OUT_1 [OUT_2 ...] [--t-stop auto] [--drift-time 5] [--csv FILE]

The method of tools/column_deposit.py, applied in the lab frame: the deposit is the body of the sand
(summation density above 0.5 rho0, so sprayed particles are left out) upstream of the wall face; its
surface is the free-surface particles of the body whose height above the bed lies between 20 % and 80 %
of the deposit's largest height above the bed (the toe, where the surface meets the bed, and the top
by the wall are left out); in 3D only the centre-plane slice |y - width/2| <= dx, away from the side
walls' drag. A least-squares line V = c + b H through those particles in lab coordinates (tools/
flume_case.to_lab: H horizontal the way the sand goes, V vertical) gives the slope atan(-b) in degrees
from horizontal: a deposit at the angle of repose gives atan(mu_s) (30 deg for the case files),
one that flattens as the seed's did (its Fig. 8) goes to 0. The bed itself falls at -flume_angle.
t_stop: given, or (auto) the first output from which the 99th percentile of the deposit's speeds stays
below --rest-speed. Drift: slope(t_stop + settle + drift_time) - slope(t_stop + settle), from the outputs
nearest those times (--settle, 0 by default, skips the last sand that slides over the wall after
t_stop; the run must reach t_stop + settle + drift_time: 5 s after the flow stops means -t_end of
about 8 s).
"""
import argparse
import csv
import math
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from column_deposit import nearest  # noqa: E402
from flume_case import flume_geometry, to_lab  # noqa: E402
from gisph_h5 import options_of  # noqa: E402


def deposit_at(step, geom):
    pos, kind = step["position"][...], step["kind"][...]
    up = geom["up"]
    body = (kind == 0) & (step["density"][...] > 0.5 * geom["rho"]) & (pos[:, 0] < geom["wall_face"])
    if geom["dim"] == 3:
        body &= np.abs(pos[:, 1] - 0.5 * geom["width"]) <= geom["dx"]
    speed = np.linalg.norm(step["velocity"][...], axis=1)
    surface = body & (step["free_surface"][...] > 0.5)
    height = float(pos[body, up].max()) if body.any() else math.nan
    band = surface & (pos[:, up] > 0.2 * height) & (pos[:, up] < 0.8 * height)
    h, v = to_lab(pos[band, 0], pos[band, up], geom["angle"])
    b = np.polyfit(h, v, 1)[0] if band.sum() >= 3 else math.nan
    return {"time": float(step.attrs["time"]), "slope_deg": math.degrees(math.atan(-b)),
            "surface_particles": int(band.sum()), "height_above_bed": height,
            "p99_speed": float(np.percentile(speed[body], 99)) if body.any() else math.nan,
            "deposit_particles": int(body.sum())}


def summarise(output_dir, t_stop, drift_time, rest_speed, settle=0.0):
    with h5py.File(os.path.join(output_dir, "fields.h5"), "r") as f:
        opts = options_of(f)
        geom = flume_geometry(opts)
        rows = [deposit_at(f["steps"][n], geom) for n in sorted(f["steps"].keys())]
    if t_stop is None:  # the first output after which the deposit stays at rest
        moving = [r["time"] for r in rows if not r["p99_speed"] < rest_speed]
        after = [r for r in rows if not moving or r["time"] > max(moving)]
        t_stop = after[0]["time"] if after else math.nan
    repose = float(opts["-friction_angle"]) if geom["rheology"] == "mc_bingham" else \
        math.degrees(math.atan(float(opts["-mu_s"])))
    out = {"output_dir": output_dir, "angle": geom["angle"], "model": geom["rheology"], "dim": geom["dim"],
           "dx": geom["dx"], "repose_deg": repose, "t_stop": t_stop, "t_last": rows[-1]["time"]}
    if math.isnan(t_stop):
        return out, rows
    start, end = nearest(rows, t_stop + settle), nearest(rows, t_stop + settle + drift_time)
    spacing = float(np.median(np.diff([r["time"] for r in rows]))) if len(rows) > 1 else 0.0
    out.update({"t_start": start["time"], "slope_stop_deg": start["slope_deg"], "t_end": end["time"],
                "slope_end_deg": end["slope_deg"], "slope_drift_deg": end["slope_deg"] - start["slope_deg"],
                "height_start_m": start["height_above_bed"], "height_end_m": end["height_above_bed"],
                # the outputs fall on the clock's steps, not exactly on t_stop + drift_time
                "reached_drift_time": end["time"] >= t_stop + settle + drift_time - 0.5 * spacing})
    return out, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output_dirs", nargs="+")
    ap.add_argument("--t-stop", default="auto", help="[s] or auto")
    ap.add_argument("--drift-time", type=float, default=5.0, help="[s]")
    ap.add_argument("--rest-speed", type=float, default=0.05, help="auto t_stop: p99 speed below this [m/s]")
    ap.add_argument("--settle", type=float, default=0.0,
                    help="[s] the drift starts this long after t_stop (the last sand over the wall settles)")
    ap.add_argument("--history", action="store_true", help="print the slope at every output")
    ap.add_argument("--csv")
    a = ap.parse_args()
    t_stop = None if a.t_stop == "auto" else float(a.t_stop)
    results = []
    for d in a.output_dirs:
        s, rows = summarise(d, t_stop, a.drift_time, a.rest_speed, a.settle)
        results.append(s)
        if a.history:
            for r in rows:
                print(f"  {r['time']:7.3f} s  slope {r['slope_deg']:6.2f} deg  ({r['surface_particles']} surface "
                      f"particles, height {r['height_above_bed']:.3f} m, p99 speed {r['p99_speed']:.3f} m/s)")
        if "slope_stop_deg" in s:
            print(f"{d}: {s['dim']}D {s['model']} {s['angle']:g} deg: t_stop {s['t_stop']:.2f} s; slope "
                  f"{s['slope_stop_deg']:.2f} deg at {s['t_start']:.2f} s, {s['slope_end_deg']:.2f} deg at "
                  f"{s['t_end']:.2f} s (height {s['height_start_m']:.3f} -> {s['height_end_m']:.3f} m; drift "
                  f"{s['slope_drift_deg']:+.2f} deg{'' if s['reached_drift_time'] else ', run too short'}); "
                  f"angle of repose {s['repose_deg']:.2f} deg")
        else:
            print(f"{d}: the deposit does not come to rest by t = {s['t_last']:.2f} s (p99 speed >= {a.rest_speed} m/s)")
    if a.csv:
        keys = sorted({k for s in results for k in s}, key=lambda k: list(results[0]).index(k)
                      if k in results[0] else 99)
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(results)


if __name__ == "__main__":
    main()
