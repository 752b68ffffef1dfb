"""2D granular column collapse (input/column_collapse_2d.opts: dry sand, mu(I), mu_s = tan 30 deg,
a 0.1 m x 0.1 m column, dx 5 mm, nu_max 1e4 m2/s) run to 3 s: the deposit is at rest from
t_stop = 2 s (99 % of the particles slower than 1.5e-3 m/s, every particle of the body slower than
1e-2 m/s; the front stops at 0.5 s, what still moves is the top sinking by about 0.5 mm/s as the
deposit compacts; round-off alone spreads that 99 % speed over 0.95-1.02e-3 m/s, docs/stability.md), its flank slope (tools/column_deposit.py: a line fitted to the
free-surface particles between 20 % and 80 % of the deposit height) changes by at most 0.5 deg from
2 s to 3 s, the slope
lies between 0 and atan(mu_s) (a heap that has flowed cannot stand steeper than its static friction),
at most 3 % of the particles are lost (single particles sprayed ahead of the front leave the
open end of the domain: a known defect, input/column_collapse_2d.opts), and the runout of the deposit
(the largest connected body, tools/column_deposit.py) is within 10 % of Lube et al. (2005),
(Lf - Li) / Li = 1.2 a (measured +5.5 %; +13 % with the harmonic pair viscosity; the runout moves by
several per cent with changes at solver tolerance, docs/stability.md). What the slope is
against atan(mu_s) is printed, not asserted: the flank stands at about 25.5 deg, not 30 deg
(docs/stability.md, "Granular column: deposit slope"). The same collapse with -wall_pressure
tangent_extrapolated runs to the end, comes to rest and stays within 10 % of Lube's runout (measured
+7.4 %)."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
import column_deposit as cd
import gisph_testlib as lib

CASE = os.path.join(lib.INPUT_DIR, "column_collapse_2d.opts")
T_STOP, DRIFT_TIME, MU_S = 2.0, 1.0, 0.57735


def collapse(name, *extra):
    """The summary of tools/column_deposit.py for the case run to T_STOP + DRIFT_TIME with extra options."""
    out = lib.scratch(name)
    lib.run(["-options_file", CASE, "-t_end", repr(T_STOP + DRIFT_TIME), "-output_dir", out, "-log_interval", "100000",
             *extra], ranks=2)
    return cd.summarise(out, T_STOP, DRIFT_TIME)


def main():
    r = collapse("column")
    repose = math.degrees(math.atan(MU_S))
    results = [
        (f"at rest after {r['t_stop']:.2f} s: 99th percentile speed {r['p99_speed_after_stop']:.2e} m/s <= 1.5e-3",
         r["p99_speed_after_stop"] <= 1.5e-3),
        (f"at rest after {r['t_stop']:.2f} s: max speed {r['max_speed_after_stop']:.2e} m/s <= 1e-2",
         r["max_speed_after_stop"] <= 1e-2),
        (f"flank slope {r['slope_stop_deg']:.2f} -> {r['slope_end_deg']:.2f} deg from {r['t_stop']:.2f} to "
         f"{r['t_end']:.2f} s: drift {r['slope_drift_deg']:+.3f} deg, |.| <= 0.5", abs(r["slope_drift_deg"]) <= 0.5),
        (f"flank slope {r['slope_end_deg']:.2f} deg in (0, atan(mu_s) = {repose:.2f}] "
         f"(short of atan(mu_s) by {repose - r['slope_end_deg']:.1f} deg)", 0 < r["slope_end_deg"] <= repose),
        (f"particles {r['particles_first']} -> {r['particles_last']}: at most 3 % lost (sprayed out of the domain)",
         r["particles_last"] >= 0.97 * r["particles_first"]),
        (f"runout of the deposit {r['runout_end']:.3f} m against Lube et al. (2005) {r['runout_lube']:.3f} m "
         f"({100 * (r['runout_end'] / r['runout_lube'] - 1):+.1f} %, |.| <= 10 %)",
         abs(r["runout_end"] / r["runout_lube"] - 1) <= 0.10),
    ]
    print(f"height {r['height_end']:.4f} m (Lube: the initial 0.1 m for a < 1.15); sprayed particles reach "
          f"{r['runout_spray_end']:.3f} m")
    # -wall_pressure tangent_extrapolated: the front's tip on the bed once extrapolated its own gradient onto
    # the bed and ran away at step 410 (free-surface particles now keep the hydrostatic rule)
    t = collapse("column_tangent", "-wall_pressure", "tangent_extrapolated")
    results.append((f"-wall_pressure tangent_extrapolated: runs to {t['t_end']:.2f} s, at rest (99th percentile speed "
                    f"{t['p99_speed_after_stop']:.2e} m/s <= 1.5e-3), runout {t['runout_end']:.3f} m "
                    f"({100 * (t['runout_end'] / t['runout_lube'] - 1):+.1f} % of Lube's, |.| <= 10 %)",
                    t["p99_speed_after_stop"] <= 1.5e-3 and abs(t["runout_end"] / t["runout_lube"] - 1) <= 0.10))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
