"""tools/flume_deposit.py (issue 5 item 6) on deposits of known slope, without running the solver.

A synthetic fields.h5 holds a deposit behind the end wall of a 45 deg flume whose free surface lies at
a known angle from horizontal in the lab frame: a particle lattice in the flume frame, cut by that
plane, its top layer flagged free-surface, plus a few sprayed particles (low density) the tool must
ignore. Asserted:
 - a deposit at rest at 30 deg: slope within 0.5 deg at t_stop and after the drift time, drift within
   0.2 deg of 0, t_stop found (auto) at the first output at rest;
 - a deposit creeping from 30 to 24 deg over 5 s: the drift within 0.5 deg of -6 deg;
 - a deposit still moving at its last output is reported as not at rest."""
import math
import os
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
from flume_case import to_lab  # noqa: E402
import gisph_testlib as lib  # noqa: E402

TOOL = os.path.join(os.path.dirname(__file__), "..", "tools", "flume_deposit.py")
ANGLE, DX, RHO = 45.0, 0.01, 1379.0
SAND_LENGTH, RUN = 0.5, 1.8
WALL_FACE = SAND_LENGTH + RUN
OPTIONS = {"-flume_angle": ANGLE, "-dim": 2, "-dx": DX, "-flume_sand_length": SAND_LENGTH,
           "-flume_sand_height": 0.3, "-flume_run": RUN, "-flume_wall_height": 0.3,
           "-flume_wall_thickness": 0.03, "-rho": RHO, "-rheology": "mu_i", "-mu_s": math.tan(math.radians(30))}


def deposit(slope_deg, depth_at_wall=0.25):
    """Flume-frame positions and free-surface flags of a deposit whose surface is slope_deg from horizontal."""
    xs = np.arange(WALL_FACE - 1.5 + DX / 2, WALL_FACE, DX)
    zs = np.arange(DX / 2, 0.4, DX)
    x, z = (a.ravel() for a in np.meshgrid(xs, zs))
    h, v = to_lab(x, z, ANGLE)
    hc, vc = to_lab(np.array([WALL_FACE]), np.array([depth_at_wall]), ANGLE)
    beta = math.radians(slope_deg)
    # signed distance below the surface plane V = vc + tan(beta) (hc - H), along its normal
    below = ((vc[0] + math.tan(beta) * (hc[0] - h)) - v) * math.cos(beta)
    keep = below > 0
    return x[keep], z[keep], below[keep] < DX


def write_output(directory, slopes, speeds):
    os.makedirs(directory, exist_ok=True)
    with h5py.File(os.path.join(directory, "fields.h5"), "w") as f:
        f.attrs["options"] = "\n".join(f"{k} {v}" for k, v in OPTIONS.items())
        for n, (t, slope, speed) in enumerate(zip(np.arange(len(slopes)) * 0.5, slopes, speeds)):
            x, z, surface = deposit(slope)
            # spray: three fast particles of low density above the deposit, not part of it
            x = np.concatenate([x, WALL_FACE - np.array([0.3, 0.5, 0.7])])
            z = np.concatenate([z, [0.9, 0.95, 1.0]])
            surface = np.concatenate([surface, [True] * 3])
            density = np.where(np.arange(len(x)) < len(x) - 3, RHO, 0.2 * RHO)
            velocity = np.zeros((len(x), 3))
            velocity[:, 0] = speed
            velocity[-3:, 0] = 5.0
            g = f.create_group(f"steps/{n:06d}")
            g.attrs["time"] = t
            g["position"] = np.column_stack([x, z, np.zeros_like(x)])
            g["kind"] = np.zeros(len(x), dtype=np.int64)
            g["velocity"] = velocity
            g["density"] = density
            g["free_surface"] = surface.astype(float)


def run_tool(directory, csv_path):
    proc = subprocess.run([sys.executable, TOOL, directory, "--csv", csv_path], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(proc.stdout + proc.stderr)
    rows = np.genfromtxt(csv_path, delimiter=",", names=True, dtype=None, encoding=None)
    return proc.stdout, rows


def main():
    results = []
    base = lib.scratch("deposit_tool")
    # at rest at 30 deg from t = 1 s (moving before), outputs every 0.5 s to 7 s
    n = 15
    speeds = [0.5, 0.2] + [0.0] * (n - 2)
    write_output(os.path.join(base, "rest"), [30.0] * n, speeds)
    _, r = run_tool(os.path.join(base, "rest"), os.path.join(base, "rest.csv"))
    results.append((f"deposit at rest at 30 deg: slope {float(r['slope_stop_deg']):.2f} deg at t_stop, "
                    f"{float(r['slope_end_deg']):.2f} deg 5 s later (within 0.5 deg)",
                    abs(float(r["slope_stop_deg"]) - 30) < 0.5 and abs(float(r["slope_end_deg"]) - 30) < 0.5))
    results.append((f"  drift {float(r['slope_drift_deg']):+.2f} deg (within 0.2 deg of 0)",
                    abs(float(r["slope_drift_deg"])) < 0.2))
    results.append((f"  t_stop {float(r['t_stop']):.2f} s (the first output at rest: 1.00 s)",
                    abs(float(r["t_stop"]) - 1.0) < 1e-9))
    # creeping: 30 deg at rest from t = 1 s, then 1.2 deg/s flatter, below the rest-speed threshold
    slopes = [30.0, 30.0] + [30.0 - 1.2 * 0.5 * k for k in range(n - 2)]
    write_output(os.path.join(base, "creep"), slopes, [0.5, 0.2] + [0.01] * (n - 2))
    _, r = run_tool(os.path.join(base, "creep"), os.path.join(base, "creep.csv"))
    results.append((f"creeping deposit 30 -> 24 deg in 5 s: drift {float(r['slope_drift_deg']):+.2f} deg "
                    "(within 0.5 deg of -6)", abs(float(r["slope_drift_deg"]) + 6.0) < 0.5))
    # still moving at the last output
    write_output(os.path.join(base, "moving"), [30.0] * 4, [0.5] * 4)
    out = subprocess.run([sys.executable, TOOL, os.path.join(base, "moving")], capture_output=True, text=True)
    results.append(("a deposit still moving is reported as not at rest", "does not come to rest" in out.stdout))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
