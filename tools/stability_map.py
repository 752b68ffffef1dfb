#!/usr/bin/env python3
"""Largest stable time step against viscosity, implicit and explicit viscous term.

  /usr/bin/python3 tools/stability_map.py [--ranks 2] [--steps 40] [--out docs/bench]

Case: the 2D Poiseuille channel (input/poiseuille_2d_newtonian.opts, dx 5 mm, 26 across) with
-nu NU, started from rest, run for --steps steps of dt. A run is stable when it finishes (no
instability detected, no failed solve) and its maximum speed stays below 1.5 times the analytic
centre-line speed F L^2 / (8 nu) plus F dt. For each nu the largest stable dt of the grid is reported,
with the explicit estimate 0.125 h^2 / nu. Writes stability_map.csv and .png into --out.
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

from gisph_env import mpi_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(ROOT, "input", "poiseuille_2d_newtonian.opts")
F, L, DX, H = 1000.0 / 0.6 / 1000.0, 0.13, 0.005, 1.5 * 0.005
NUS = [1e-6, 1e-4, 1e-2, 1e0, 1e2, 1e4]
DTS = [1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1]


def stable(args, env, nu, dt, scheme):
    out = tempfile.mkdtemp(prefix="gisph_stab_")
    cmd = ["mpirun", "-n", str(args.ranks), "--oversubscribe", args.binary, "-options_file", CASE, "-nu", repr(nu),
           "-dt", repr(dt), "-t_end", repr(args.steps * dt), "-output_interval", repr(args.steps * dt),
           "-viscosity_scheme", scheme, "-output_dir", out, "-log_interval", "100000"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        return False
    with h5py.File(os.path.join(out, "fields.h5"), "r") as f:
        g = f["steps"][sorted(f["steps"].keys())[-1]]
        speed = np.linalg.norm(g["velocity"][...][g["kind"][...] == 0], axis=1).max()
    return bool(np.isfinite(speed) and speed <= 1.5 * F * L**2 / (8 * nu) + F * dt)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ranks", type=int, default=2)
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "granular_isph"))
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "bench"))
    a = p.parse_args()
    env = mpi_env()
    rows = []
    for nu in NUS:
        row = {"nu": nu, "explicit_estimate": 0.125 * H * H / nu}
        for scheme in ("implicit", "explicit"):
            largest = 0.0
            for dt in DTS:
                if scheme == "explicit" and dt > 100 * row["explicit_estimate"]:
                    break  # far beyond the explicit limit: unstable, no need to run
                if stable(a, env, nu, dt, scheme):
                    largest = dt
                elif scheme == "explicit":
                    break
            row[scheme] = largest
        rows.append(row)
        print(f"nu {nu:8.0e}: largest stable dt implicit {row['implicit']:.0e}, explicit {row['explicit']:.0e} "
              f"(estimate 0.125 h^2/nu = {row['explicit_estimate']:.1e})", flush=True)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "stability_map.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4.5))
        nus = [r["nu"] for r in rows]
        ax.loglog(nus, [max(r["implicit"], 1e-7) for r in rows], "o-", label="implicit (largest dt tried: 0.1 s)")
        ax.loglog(nus, [max(r["explicit"], 1e-7) for r in rows], "s-", label="explicit")
        ax.loglog(nus, [r["explicit_estimate"] for r in rows], "k--", label="0.125 h^2 / nu")
        ax.set_xlabel("nu [m2/s]")
        ax.set_ylabel("largest stable dt [s]")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "stability_map.png"), dpi=120)
    except ImportError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
