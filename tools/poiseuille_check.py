#!/usr/bin/env python3
"""Error of a Poiseuille run against the analytic profile (steady, or the start-up series).

  /usr/bin/python3 tools/poiseuille_check.py OUTPUT_DIR [--width L] [--step NAME] [--steady]

Reads the fluid particles of one step of OUTPUT_DIR/fields.h5 (the last by default), with F (the
body force, -gravity) and nu read from the options stored in the file.

Plane channel (2D, -fluid_box_0, walls at y = 0 and y = L): prints the centre-line error and the L2
error over all fluid particles, both relative to u_max, against
u(y, t) = F/(2 nu) y (L - y) - sum_n 4 F L^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi y / L) exp(-(2n+1)^2 pi^2 nu t / L^2).

Hagen-Poiseuille pipe (3D, -fluid_cylinder_0 of radius R, axis along x, y or z): prints the centre
error, the L2 error of the axial velocity over all fluid particles relative to u_max and the flow rate
against
u(r, t) = F R^2/(4 nu) (1 - r^2/R^2) - sum_n 2 F R^2 / (nu l_n^3 J1(l_n)) J0(l_n r/R) exp(-l_n^2 nu t/R^2)
(l_n the zeros of J0; the series needs scipy), Q = pi F R^4 / (8 nu). The flow rate of the particles
is Q_h = sum_i u_i V_i / length, V_i = dx^3 the particle volume and length the cylinder's length (the
period): the volume integral of u over the periodic pipe divided by its length.
"""
import argparse
import json
import sys

import h5py
import numpy as np
from gisph_h5 import options_of, read_step


def analytic(y, t, F, nu, L, terms=200):
    u = F / (2 * nu) * y * (L - y)
    if np.isfinite(t):
        for n in range(terms):
            k = 2 * n + 1
            u -= 4 * F * L**2 / (nu * np.pi**3 * k**3) * np.sin(k * np.pi * y / L) * np.exp(-k**2 * np.pi**2 * nu * t / L**2)
    return u


def profile_errors(t, u, exact, centre, umax):
    """The errors of a velocity profile u against the exact one, relative to the peak speed umax."""
    return {
        "time": t,
        "u_max_analytic": umax,
        "centre_error": float(np.max(np.abs(u[centre] - exact[centre])) / umax) if centre.any() else float("nan"),
        "l2_error": float(np.sqrt(np.mean((u - exact) ** 2)) / umax),
        "linf_error": float(np.max(np.abs(u - exact)) / umax),
    }


def wall_friction(opts, g, axis):
    """With -output_wall_force: the walls' viscous force along the flow over the body force on the fluid
    (rho F V, steady flow: 1 less the share the walls take through the pressure), and the spread of that
    force over the wall's slices across the flow, (max - min) / mean (periodic flow is the same in every
    slice); {} without the field."""
    if "wall_force" not in g:
        return {}
    wall = g["kind"] != 0
    dx, dim = float(opts["-dx"]), int(opts["-dim"])
    body = float(opts["-rho"]) * float(opts["-gravity"].split(",")[axis]) * np.count_nonzero(~wall) * dx**dim
    force = g["wall_force"][wall, axis]
    slices = np.floor(g["position"][wall, axis] / dx).astype(int)
    slices -= slices.min()
    per_slice = np.bincount(slices, weights=force)[np.bincount(slices) > 0]
    return {"wall_friction_ratio": float(force.sum() / body),
            "wall_friction_spread": float((per_slice.max() - per_slice.min()) / per_slice.mean())}


def errors(output_dir, width=None, step=None, steady=False):
    opts, g, t = read_step(output_dir, step)
    fluid = g["kind"] == 0
    y = g["position"][fluid, 1]
    u = g["velocity"][fluid, 0]
    F = float(opts["-gravity"].split(",")[0])
    nu = float(opts["-nu"])
    if width is None:
        box = [float(v) for v in opts["-fluid_box_0"].split(",")]
        width = box[3] - box[1]
    umax = F * width**2 / (8 * nu)
    exact = analytic(y, np.inf if steady else t, F, nu, width)
    dx = float(opts["-dx"])
    centre = np.abs(y - width / 2) < 0.51 * dx  # the two layers next to the centre line
    return {
        **profile_errors(t, u, exact, centre, umax),
        **wall_friction(opts, g, 0),
        "particles": int(fluid.sum()),
    }


def pipe_analytic(r, t, F, nu, R, terms=100):
    u = F * R**2 / (4 * nu) * (1 - (r / R) ** 2)
    if np.isfinite(t):
        from scipy.special import j0, j1, jn_zeros
        for lam in jn_zeros(0, terms):
            u -= 2 * F * R**2 / (nu * lam**3 * j1(lam)) * j0(lam * r / R) * np.exp(-lam**2 * nu * t / R**2)
    return u


def pipe_errors(output_dir, step=None, steady=False):
    opts, g, t = read_step(output_dir, step)
    fluid = g["kind"] == 0
    x = g["position"][fluid]
    v = g["velocity"][fluid]
    ends = np.array([float(s) for s in opts["-fluid_cylinder_0"].split(",")]).reshape(2, 3)
    axis = int(np.argmax(np.abs(ends[1] - ends[0])))
    length = abs(ends[1, axis] - ends[0, axis])
    R = float(opts["-fluid_cylinder_0_radius"])
    F = float(opts["-gravity"].split(",")[axis])
    nu = float(opts["-nu"])
    dx = float(opts["-dx"])
    cross = [a for a in range(3) if a != axis]
    r = np.hypot(x[:, cross[0]] - ends[0, cross[0]], x[:, cross[1]] - ends[0, cross[1]])
    u = v[:, axis]
    umax = F * R**2 / (4 * nu)
    exact = pipe_analytic(r, np.inf if steady else t, F, nu, R)
    centre = r < 0.75 * dx  # the particles next to the axis
    q_exact = np.pi * F * R**4 / (8 * nu)
    q = float(np.sum(u) * dx**3 / length)
    return {
        **profile_errors(t, u, exact, centre, umax),
        "flow_rate": q,
        "flow_rate_analytic": float(q_exact),
        "flow_rate_error": float(q / q_exact - 1),
        "cross_flow_max": float(np.max(np.abs(v[:, cross])) / umax),
        **wall_friction(opts, g, axis),
        "particles": int(fluid.sum()),
    }


def is_pipe(output_dir):
    with h5py.File(f"{output_dir}/fields.h5", "r") as f:
        return "-fluid_cylinder_0" in options_of(f)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("output_dir")
    p.add_argument("--width", type=float)
    p.add_argument("--step")
    p.add_argument("--steady", action="store_true", help="compare with the steady profile instead of the series")
    a = p.parse_args()
    if is_pipe(a.output_dir):
        print(json.dumps(pipe_errors(a.output_dir, a.step, a.steady), indent=1))
    else:
        print(json.dumps(errors(a.output_dir, a.width, a.step, a.steady), indent=1))
    sys.exit(0)
