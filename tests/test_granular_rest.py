"""Granular block at rest (input/granular_block_rest_2d.opts coarsened to dx 2 cm and 0.2 m wide, 10 x 10 particles:
mu(I), mu_s = tan 30 deg, rho 1500, free surface on top, gravity), dt = 1e-3 s:
 - -nu_max 1, 1e4 and 1e8 m2/s (1e8 on 2 ranks): the run finishes, every field of the last step is
   finite, the maximum speed after 2 s is below 1e-4 m/s, no particle has moved by more than 0.01 dx,
   and the pressure on the centre line is within 0.5 % of rho g H of rho g (H - y);
 - the explicit viscous mode at the same dt stops within 20 steps with its instability message, for
   -nu_max 1e4 and 1e8 (0.125 h^2 / nu = 1.1e-8 s and 1.1e-12 s; at nu_max 1, 9 times the limit, the
   speed grows by less than the detector's factor 10 per step and -speed_limit stops it at step 21).
   The message comes from the growth detector or from the speed limit, which names the explicit limit
   too: the mu(I) viscosity falls as the shear rate grows (to 9.5 m2/s at nu_max 1e4 by step 12), so
   the growth per step is chaotic and may stay below the factor 10 until the speed limit is reached;
 - without gravity the pressure is 0 everywhere (I = infinity) and the shear rate 0: 100 steps stay
   exactly at rest with nu = 0 and nothing non-finite.
docs/stability.md, "Rheology at the extremes", has the measurements at dx 1 cm and the 1e5-step run."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib

CASE = os.path.join(lib.INPUT_DIR, "granular_block_rest_2d.opts")
COARSE = ["-dx", "0.02", "-domain_lo", "-0.06,-0.06", "-domain_hi", "0.26,0.36", "-wall_box_0", "0,0,0.2,0.3",
          "-fluid_box_0", "0,0,0.2,0.2"]
RHO, G, H, DX = 1500.0, 9.81, 0.2, 0.02


def finite(data):
    return all(np.all(np.isfinite(v)) for k, v in data.items() if k != "attrs" and v.dtype.kind == "f")


def main():
    results = []
    for nu_max, ranks in ((1.0, 1), (1e4, 1), (1e8, 2)):
        out = lib.scratch(f"granular_rest_{nu_max:g}")
        lib.run(["-options_file", CASE, *COARSE, "-nu_max", repr(nu_max), "-t_end", "2", "-output_interval", "2",
                 "-output_dir", out, "-log_interval", "100000"], ranks=ranks)
        first, last = lib.read_step(out, "000000"), lib.read_step(out)
        fluid = last["kind"] == 0
        speed = np.linalg.norm(last["velocity"][fluid], axis=1).max()
        moved = np.abs(last["position"][fluid] - first["position"][fluid]).max()
        x, p = last["position"], last["pressure"]
        line = fluid & (np.abs(x[:, 0] - 0.11) < 0.51 * DX)
        p_err = np.max(np.abs(p[line] - RHO * G * (H - x[line, 1]))) / (RHO * G * H)
        label = f"nu_max {nu_max:g} ({ranks} rank{'s' if ranks > 1 else ''})"
        results.append((f"{label}: every field finite at t = 2 s", finite(last)))
        results.append((f"{label}: max speed {speed:.2e} m/s after 2 s < 1e-4", speed < 1e-4))
        results.append((f"{label}: largest displacement {moved / DX:.2e} dx <= 1e-2 dx", moved <= 1e-2 * DX))
        results.append((f"{label}: centre-line pressure within {100 * p_err:.3f} % of rho g H (<= 0.5 %)",
                        p_err <= 0.005))
    for nu_max in (1e4, 1e8):
        out = lib.scratch(f"granular_rest_explicit_{nu_max:g}")
        proc = lib.run(["-options_file", CASE, *COARSE, "-nu_max", repr(nu_max), "-viscosity_scheme", "explicit",
                        "-max_steps", "20", "-output_dir", out, "-log_interval", "100000"], ranks=1, check=False)
        text = proc.stdout + proc.stderr
        lines = [s for s in text.splitlines() if "the explicit viscous step is unstable" in s]
        results.append((f"explicit, nu_max {nu_max:g}, dt 1e-3 s: exit {proc.returncode} (2), "
                        f"'{lines[0][:90] if lines else text[-200:]}...'", proc.returncode == 2 and len(lines) == 1))
    out = lib.scratch("granular_rest_zero_p")
    lib.run(["-options_file", CASE, *COARSE, "-gravity", "0,0", "-max_steps", "100", "-output_interval", "0.1",
             "-output_dir", out, "-log_interval", "100000"], ranks=1)
    last = lib.read_step(out)
    fluid = last["kind"] == 0
    results.append((f"no gravity (p = 0, I = infinity, gdot = 0): 100 steps, finite, |v| max "
                    f"{np.abs(last['velocity'][fluid]).max():.1e} = 0, nu max {last['viscosity'][fluid].max():.1e} = 0, "
                    f"|p| max {np.abs(last['pressure'][fluid]).max():.1e} = 0",
                    finite(last) and last["attrs"]["step"] == 100 and not np.any(last["velocity"][fluid])
                    and not np.any(last["viscosity"][fluid]) and not np.any(last["pressure"][fluid])))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
