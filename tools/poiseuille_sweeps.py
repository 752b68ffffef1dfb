#!/usr/bin/env python3
"""Speed/accuracy trade on the 2D Poiseuille channel (input/poiseuille_2d_newtonian.opts).

  /usr/bin/python3 tools/poiseuille_sweeps.py [--ranks 2] [--out docs/bench]

Three sweeps, each point one run on `--ranks` ranks, error against the analytic solution and wall
time of the whole run (median of --repeats runs):
  dx    : 10, 5, 2.5 mm (13, 26, 52 particles across); steady L2 error at t = 0.25 s; observed order
  dt    : 1e-5 .. 1e-2 s at dx 5 mm; error against the start-up series at t = tau_1 (the time step
          matters only in the transient: backward Euler is exact at steady state)
  rtol  : 1e-3 .. 1e-10 for both KSPs at dx 5 mm, dt 1e-3 s; steady L2 error
Writes poiseuille_sweeps.csv and poiseuille_sweeps.png into --out.
"""
import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import poiseuille_check as pc

ROOT = os.path.dirname(HERE)
CASE = os.path.join(ROOT, "input", "poiseuille_2d_newtonian.opts")
from gisph_env import mpi_env

ENV = mpi_env()
L, NU = 0.13, 0.1
TAU1 = L**2 / (np.pi**2 * NU)


def geometry(dx):
    # a strip 0.12 m long: at least 3 kernel supports at the coarsest dx
    layers = 3 * dx
    return ["-dx", repr(dx), "-domain_lo", f"0,{-layers!r}", "-domain_hi", f"0.12,{L + layers!r}",
            "-wall_box_0", f"0,0,0.12,{L!r}", "-fluid_box_0", f"0,0,0.12,{L!r}"]


def run(args, options, repeats):
    times, out = [], None
    for _ in range(repeats):
        out = tempfile.mkdtemp(prefix="gisph_sweep_")
        cmd = ["mpirun", "-n", str(args.ranks), "--oversubscribe", args.binary, "-options_file", CASE,
               "-output_dir", out, "-log_interval", "100000"] + options
        start = time.perf_counter()
        subprocess.run(cmd, env=ENV, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return out, statistics.median(times)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ranks", type=int, default=2)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "granular_isph"))
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "bench"))
    a = p.parse_args()
    rows = []
    for dx in (0.01, 0.005, 0.0025):
        out, wall = run(a, geometry(dx), a.repeats)
        e = pc.errors(out, steady=True)
        rows.append({"sweep": "dx", "value": dx, "error": e["l2_error"], "centre_error": e["centre_error"],
                     "wall_s": wall})
    for dt in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5):
        steps = max(1, int(round(TAU1 / dt)))
        out, wall = run(a, ["-dt", repr(TAU1 / steps), "-t_end", repr(TAU1), "-output_interval", repr(TAU1)],
                        1 if dt < 1e-4 else a.repeats)
        e = pc.errors(out)
        rows.append({"sweep": "dt", "value": TAU1 / steps, "error": e["l2_error"], "centre_error": e["centre_error"],
                     "wall_s": wall})
    for rtol in (1e-3, 1e-4, 1e-6, 1e-8, 1e-10):
        out, wall = run(a, ["-visc_ksp_rtol", repr(rtol), "-ppe_ksp_rtol", repr(rtol)], a.repeats)
        e = pc.errors(out, steady=True)
        rows.append({"sweep": "rtol", "value": rtol, "error": e["l2_error"], "centre_error": e["centre_error"],
                     "wall_s": wall})
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "poiseuille_sweeps.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    dxs = [r for r in rows if r["sweep"] == "dx"]
    orders = [np.log(dxs[k]["error"] / dxs[k + 1]["error"]) / np.log(dxs[k]["value"] / dxs[k + 1]["value"])
              for k in range(len(dxs) - 1)]
    print("sweep,value,l2_error,centre_error,wall_s")
    for r in rows:
        print(f"{r['sweep']},{r['value']:.3g},{r['error']:.3e},{r['centre_error']:.3e},{r['wall_s']:.2f}")
    print("observed order (L2) between successive dx: " + ", ".join(f"{o:.2f}" for o in orders))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4.5))
        for sweep, marker in (("dx", "o-"), ("dt", "s-"), ("rtol", "^-")):
            pts = [r for r in rows if r["sweep"] == sweep]
            ax.loglog([r["wall_s"] for r in pts], [r["error"] for r in pts], marker, label=sweep)
            for r in pts:
                ax.annotate(f"{r['value']:.0e}", (r["wall_s"], r["error"]), fontsize=7)
        ax.set_xlabel(f"wall time of the run [s], {a.ranks} ranks")
        ax.set_ylabel("L2 error / u_max")
        ax.set_title("2D Poiseuille: error against cost")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "poiseuille_sweeps.png"), dpi=120)
    except ImportError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
