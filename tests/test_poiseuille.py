"""2D plane Poiseuille flow (seed parameters: rho 1000, nu 0.1 m2/s, width 0.13 m, F = 1000/0.6/rho,
26 particles across) against the analytic solution:
 - steady: centre-line error <= 1 % and L2 error <= 1 % of u_max; the walls' viscous force within 3 % of
   the body force and the same in every slice along the channel; with -wall_pressure tangent_extrapolated
   within 1 %;
 - start-up: |u - u_series| <= 1 % of u_max at y/L = 0.1, 0.25, 0.5 at the tabulated times of
   benchmarks.md section 1.2 (t / tau_1 = 0.222 ... 9.87), with dt = tau_1 / 100;
 - the series itself reproduces the tabulated u/v0 of benchmarks.md to 1e-4;
 - rank independence: 2 ranks equal 1 rank to 100 rtol u_max (rtol the viscous solve's default of a
   Newtonian scene, 1e-6: 1e-4 u_max; the pressure solve's default is the same);
 - implicit against explicit at nu dt / dx^2 = 10: implicit matches the steady profile within 1 %,
   explicit detects its instability and stops with one line and a non-zero exit."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
import gisph_testlib as lib
import poiseuille_check as pc

CASE = os.path.join(lib.INPUT_DIR, "poiseuille_2d_newtonian.opts")
F, NU, L = 1000.0 / 0.6 / 1000.0, 0.1, 0.13
UMAX = F * L**2 / (8 * NU)
# the channel's flow is the viscous solve's; its default rtol is the pressure solve's too
RTOL = lib.NEWTONIAN_RTOL
TAU1 = L**2 / (np.pi**2 * NU)
# benchmarks.md 1.2 (Morris set, tau_1 = 0.1013 s): t [s] -> u/v0 at y/L = 0.10, 0.25, 0.50
TABLE = {0.0225: (0.10037, 0.16192, 0.17862), 0.0450: (0.15488, 0.28144, 0.33877),
         0.1125: (0.25493, 0.50958, 0.65999), 0.2250: (0.32539, 0.67079, 0.88798),
         0.5000: (0.35771, 0.74475, 0.99258), 1.0000: (0.35998, 0.74996, 0.99995)}
MORRIS_TAU1 = 1e-3**2 / (np.pi**2 * 1e-6)


def profile_at(data, fractions):
    """u at the given y/L, interpolated between the mean velocities of the particle layers."""
    fluid = data["kind"] == 0
    y, u = data["position"][fluid, 1], data["velocity"][fluid, 0]
    layers = np.unique(np.round(y, 5))
    means = np.array([u[np.abs(y - yl) < 1e-5].mean() for yl in layers])
    return np.interp(np.array(fractions) * L, layers, means)


def main():
    results = []
    # the series against the table
    worst = 0.0
    for t, row in TABLE.items():
        got = pc.analytic(np.array([0.1, 0.25, 0.5]) * 1e-3, t, 1e-4, 1e-6, 1e-3) / (1e-4 * 1e-6 / (8 * 1e-6))
        worst = max(worst, np.max(np.abs(got - np.array(row))))
    results.append((f"series reproduces benchmarks.md table (worst {worst:.1e})", worst < 1e-4))
    # steady, 2 ranks, and the same on 1 rank
    outs = {}
    for ranks in (2, 1):
        outs[ranks] = lib.scratch(f"poiseuille_np{ranks}")
        lib.run(["-options_file", CASE, "-output_dir", outs[ranks], "-output_wall_force", "true"], ranks=ranks)
    e = pc.errors(outs[2], steady=True)
    results.append((f"steady (t = {e['time']:.3f} s = {e['time'] / TAU1:.1f} tau_1): centre error "
                    f"{100 * e['centre_error']:.2f} % <= 1 %", e["centre_error"] <= 0.01))
    results.append((f"steady: L2 error {100 * e['l2_error']:.2f} % <= 1 %", e["l2_error"] <= 0.01))
    # the walls' viscous force (output wall_force) carries the body force less the walls' pressure share
    # (measured 0.979: the hydrostatic wall pressure's tangential push, docs/theory.md 9.2), the same in
    # every slice of the periodic channel (ghost walls once used a stale velocity: 0.953, spread 0.18)
    results.append((f"steady: wall friction {e['wall_friction_ratio']:.4f} of the body force, within 3 %",
                    abs(e["wall_friction_ratio"] - 1) <= 0.03))
    results.append((f"steady: wall friction the same in every slice along the channel (spread "
                    f"{e['wall_friction_spread']:.1e} <= 1e-6)", e["wall_friction_spread"] <= 1e-6))
    # -wall_pressure tangent_extrapolated: the walls no longer take a share through the pressure (measured
    # 0.995 of the body force; the profile a little faster, L2 0.20 % against 0.06 %)
    out = lib.scratch("poiseuille_tangent_extrapolated")
    lib.run(["-options_file", CASE, "-output_dir", out, "-output_wall_force", "true", "-wall_pressure",
             "tangent_extrapolated"], ranks=2)
    t = pc.errors(out, steady=True)
    results.append((f"-wall_pressure tangent_extrapolated: wall friction {t['wall_friction_ratio']:.4f} of the body "
                    f"force, within 1 %; L2 error {100 * t['l2_error']:.2f} % <= 1 %",
                    abs(t["wall_friction_ratio"] - 1) <= 0.01 and t["l2_error"] <= 0.01))
    a, b = lib.read_step(outs[1]), lib.read_step(outs[2])
    diff = np.max(np.abs(a["velocity"] - b["velocity"])) / UMAX
    # to solver tolerance: the difference scales with rtol (9.5e-10 at 1e-10, 1.6e-8 at 1e-8, 1.1e-7 at 1e-6)
    limit = 100 * RTOL
    results.append((f"2 ranks equal 1 rank: max velocity difference {diff:.1e} u_max <= {limit:.0e}", diff <= limit))
    # the viscous solve's guess v^n + dt (v* - v^n)/dt of the last step (-visc_guess last_increment, the
    # default) against v^n: the same flow to solver tolerance, and near the steady state fewer iterations
    # (measured: 7.7 a step against 12 over the last 50 steps, 4 against 12 over the last 5)
    out = lib.scratch("poiseuille_guess_velocity")
    lib.run(["-options_file", CASE, "-output_dir", out, "-visc_guess", "velocity"], ranks=2)
    c = lib.read_step(out)
    diff = np.max(np.abs(c["velocity"] - b["velocity"])) / UMAX
    results.append((f"-visc_guess velocity: same flow, max velocity difference {diff:.1e} u_max <= {limit:.0e}",
                    diff <= limit))
    late = [sum(int(r["visc_its"]) for r in lib.steps_csv(d)[-50:]) / 50 for d in (outs[2], out)]
    results.append((f"steady state: {late[0]:.1f} viscous iterations a step with the last increment's guess, "
                    f"{late[1]:.1f} with v^n (<= 3/4)", late[0] <= 0.75 * late[1]))
    # start-up transient at the tabulated times
    dt = TAU1 / 100
    out = lib.scratch("poiseuille_transient")
    lib.run(["-options_file", CASE, "-dt", repr(dt), "-t_end", repr(10.2 * TAU1), "-output_interval", repr(dt),
             "-output_dir", out, "-log_interval", "10000"], ranks=2)
    steps = lib.steps(out)
    for t_morris in TABLE:
        target = t_morris / MORRIS_TAU1 * TAU1
        name = min(steps, key=lambda s: abs(int(s) * dt - target))
        data = lib.read_step(out, name)
        t = float(data["attrs"]["time"])
        got = profile_at(data, [0.1, 0.25, 0.5])
        exact = pc.analytic(np.array([0.1, 0.25, 0.5]) * L, t, F, NU, L)
        err = np.max(np.abs(got - exact)) / UMAX
        results.append((f"start-up at t = {t / TAU1:.2f} tau_1: max |u - series| = {100 * err:.2f} % of u_max <= 1 %",
                        err <= 0.01))
    # implicit against explicit at nu dt / dx^2 = 10
    dx = 0.005
    dt10 = 10 * dx**2 / NU
    out = lib.scratch("poiseuille_implicit10")
    lib.run(["-options_file", CASE, "-dt", repr(dt10), "-t_end", "0.3", "-output_dir", out], ranks=2)
    e = pc.errors(out, steady=True)
    results.append((f"implicit at nu dt/dx^2 = 10: centre error {100 * e['centre_error']:.2f} %, L2 "
                    f"{100 * e['l2_error']:.2f} % <= 1 %", e["centre_error"] <= 0.01 and e["l2_error"] <= 0.01))
    out = lib.scratch("poiseuille_explicit10")
    proc = lib.run(["-options_file", CASE, "-dt", repr(dt10), "-t_end", "0.3", "-viscosity_scheme", "explicit",
                    "-output_dir", out], ranks=2, check=False)
    ours = [l for l in proc.stderr.splitlines() if l.startswith("granular_isph:")]
    results.append((f"explicit at nu dt/dx^2 = 10 stops: exit {proc.returncode}, '{ours[0] if ours else ''}'",
                    proc.returncode != 0 and len(ours) == 1 and "unstable" in ours[0]))
    # a diverging run is detected and stopped, not continued: here the limit is set below u_max
    out = lib.scratch("poiseuille_speed_limit")
    proc = lib.run(["-options_file", CASE, "-speed_limit", "0.01", "-output_dir", out], ranks=2, check=False)
    ours = [l for l in proc.stderr.splitlines() if l.startswith("granular_isph:")]
    results.append((f"speed above -speed_limit stops the run: exit {proc.returncode}, '{ours[0] if ours else ''}'",
                    proc.returncode == 2 and len(ours) == 1 and "-speed_limit" in ours[0]
                    and os.path.exists(os.path.join(out, "fields.xmf"))))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
