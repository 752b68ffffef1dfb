"""2D Bingham channel (input/poiseuille_2d_bingham.opts: rho 1000, nu0 0.1 m2/s, tau_y 50 Pa, width
0.13 m, G = 1000 Pa / 0.6 m) against the exact solutions (tools/bingham_check.py, benchmarks.md 3):
 - Papanastasiou m = 1e4 s at dx 1.25 mm (104 particles across): plug speed within 1 % and flow
   rate within 2 % of ideal Bingham, plug half-width within one particle spacing, L2 error within
   1 % of the exact solution of the regularised law;
 - the capped law (-yield_regularisation cap) at dx 2.5 mm: L2 within 1 % of its own exact solution;
 - Picard (-visc_picard_rtol 1e-6) converges at every step of the start-up: the nonlinear residual
   |b - A v*| / |b| of the last iterate with its own viscosity falls below 1e-6 within 60 solves.
At the seed's dx 5 mm the plug is 2.4 % fast (the seed: 2.16 %); docs/verification.md has the
resolution study."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
import bingham_check as bc
import gisph_testlib as lib

CASE = os.path.join(lib.INPUT_DIR, "poiseuille_2d_bingham.opts")


def at_dx(dx):
    return ["-dx", repr(dx), "-domain_lo", f"0,{-3 * dx!r}", "-domain_hi", f"0.06,{0.13 + 3 * dx!r}"]


def main():
    results = []
    out = lib.scratch("bingham_fine")
    lib.run(["-options_file", CASE, *at_dx(0.00125), "-t_end", "0.1", "-output_dir", out, "-log_interval", "1000"],
            ranks=2)
    r = bc.check(out)
    results.append((f"plug speed {100 * r['plug_error_ideal']:+.2f} % of ideal Bingham, |.| <= 1 %",
                    abs(r["plug_error_ideal"]) <= 0.01))
    results.append((f"flow rate {100 * r['q_error_ideal']:+.2f} % of ideal Bingham, |.| <= 2 %",
                    abs(r["q_error_ideal"]) <= 0.02))
    results.append((f"plug half-width {r['y0_measured'][0]:.5f} / {r['y0_measured'][1]:.5f} m against "
                    f"{r['y0_ideal']:.5f} m: {r['y0_error_dx']:.2f} dx <= 1 dx", r["y0_error_dx"] <= 1.0))
    results.append((f"L2 error {100 * r['l2_error_regularised']:.3f} % of the regularised law's solution <= 1 %",
                    r["l2_error_regularised"] <= 0.01))
    out = lib.scratch("bingham_cap")
    lib.run(["-options_file", CASE, *at_dx(0.0025), "-t_end", "0.1", "-yield_regularisation", "cap",
             "-shear_rate_min", "1e-4", "-nu_max", "500", "-check_unused_options", "0", "-output_dir", out,
             "-log_interval", "1000"], ranks=2)
    r = bc.check(out)
    results.append((f"capped law: L2 error {100 * r['l2_error_regularised']:.3f} % of its exact solution <= 1 %",
                    r["l2_error_regularised"] <= 0.01))
    out = lib.scratch("bingham_picard")
    lib.run(["-options_file", CASE, "-t_end", "0.005", "-visc_picard_max_it", "60", "-visc_picard_rtol", "1e-6",
             "-output_dir", out], ranks=2)
    rows = lib.steps_csv(out)
    its = [int(row["picard_its"]) for row in rows]
    residuals = [float(row["picard_residual"]) for row in rows]
    results.append((f"Picard converges at every step: iterations {its}, nonlinear residuals <= "
                    f"{max(residuals):.1e} <= 1e-6", len(rows) == 5 and all(1 < k < 60 for k in its)
                    and 0 < max(residuals) <= 1e-6))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
