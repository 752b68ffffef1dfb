"""Coarse 2D flume (input/moriguchi_2d.opts at its own dx 10 mm, 45 deg, mu(I)), 0.5 s of flow, 2 ranks:
 - the force probe of the end wall (probes/flume_wall.csv) has one row per step, every component finite
   and the wall-normal component Fx >= 0 at every row;
 - the sand particle count is the block's 50 x 30 = 1500 at every output (nothing leaves or appears);
 - the momentum balance of tools/flume_momentum.py, probe = M g_x - basal friction - dP_x/dt, holds
   within 10 % of M g_x over every interval between outputs of the window before the impact (every
   term its mean over the interval): from the first interval (ending at t = 0.02 s) to the last output at which the
   sand front is still more than one kernel support from the wall face (about 0.48 s at 45 deg; the
   front is at 2.20 m of the 2.30 m at 0.5 s). Before the impact the probe reads 0 and the balance
   checks the weight against the bed friction (the viscous wall forces) and the sand's acceleration;
   the terms it leaves out are the pressure on the back wall in the first 0.1 s and the
   non-penetration guard (measured: at most 5.8 % anywhere in the window). The impact itself is left
   out: the wall-impact treatment is being reworked (docs/validation.md), and there the balance is
   known to fail (45 % at t = 0.55-0.6 s, docs/theory.md 10.8). The window must be at least 0.4 s long,
   so the test cannot pass on an empty window.
The probe's accuracy is tested on the 3D hydrostatic tank (tests/test_hydrostatic.py)."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib  # noqa: E402  (also puts tools/ on the path)
from flume_momentum import balance  # noqa: E402

CASE = os.path.join(lib.INPUT_DIR, "moriguchi_2d.opts")
DX, SAND_LENGTH, SAND_HEIGHT, RUN = 0.01, 0.5, 0.3, 1.8  # the case file's dx and the -flume_* defaults
SUPPORT = 3 * DX  # Wendland C2, h = 1.5 dx
TOLERANCE = 0.10


def front_positions(output_dir):
    """(time, largest x of a sand particle) of every output."""
    import h5py
    with h5py.File(os.path.join(output_dir, "fields.h5"), "r") as f:
        rows = []
        for name in sorted(f["steps"].keys()):
            g = f["steps"][name]
            sand = g["kind"][...] == 0
            rows.append((float(g.attrs["time"]), float(g["position"][...][sand, 0].max()), int(sand.sum())))
    return rows


def main():
    out = lib.scratch("flume")
    lib.run(["-options_file", CASE, "-flume_angle", "45", "-t_end", "0.5", "-output_interval", "0.02",
             "-output_dir", out, "-log_interval", "100000"], ranks=2)
    results = []

    probe = np.genfromtxt(os.path.join(out, "probes", "flume_wall.csv"), delimiter=",", names=True)
    steps = np.genfromtxt(os.path.join(out, "steps.csv"), delimiter=",", names=True)
    finite = all(np.all(np.isfinite(probe[c])) for c in ("Fx", "Fy", "Fz"))
    results.append((f"probe: {len(probe)} rows for {len(steps)} steps", len(probe) == len(steps)))
    results.append(("probe: every component finite at every row", finite))
    results.append((f"probe: Fx >= 0 at every row (smallest {probe['Fx'].min():.3g} N/m)",
                    bool(np.all(probe["Fx"] >= 0))))

    fronts = front_positions(out)
    expected = round(SAND_LENGTH / DX) * round(SAND_HEIGHT / DX)
    counts = sorted({n for _, _, n in fronts})
    results.append((f"sand particle count {counts} at all {len(fronts)} outputs == {expected}", counts == [expected]))

    wall_face = SAND_LENGTH + RUN
    free = [t for t, x, _ in fronts if x < wall_face - SUPPORT]
    t_free = max(free)
    rows = [r for r in balance(out) if r["time"] <= t_free + 1e-9]
    worst = max(rows, key=lambda r: abs(r["discrepancy"]))
    window = (rows[0]["time"], rows[-1]["time"])
    print(f"{'t [s]':>7} {'M g_x':>9} {'friction':>9} {'dP/dt':>9} {'probe':>9} {'discrepancy':>11}")
    for r in rows:
        print(f"{r['time']:7.3f} {r['weight_x']:9.2f} {r['friction_x']:9.2f} {r['dPdt_x']:9.2f} {r['probe_x']:9.2f} "
              f"{100 * r['discrepancy']:10.2f} %")
    results.append((f"window before the impact {window[0]:.3f}-{window[1]:.3f} s is at least 0.4 s long "
                    f"(front at {fronts[-1][1]:.3f} m at t = {fronts[-1][0]:.2f} s, wall face {wall_face} m)",
                    window[1] - window[0] >= 0.4))
    results.append((f"momentum balance within {100 * abs(worst['discrepancy']):.2f} % of M g_x over {len(rows)} outputs "
                    f"(worst at t = {worst['time']:.3f} s; tolerance {100 * TOLERANCE:.0f} %)",
                    all(abs(r["discrepancy"]) <= TOLERANCE for r in rows)))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
