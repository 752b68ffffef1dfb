#!/usr/bin/env python3
"""Error of a plane Poiseuille run against the analytic profile (steady, or the start-up series).

  /usr/bin/python3 tools/poiseuille_check.py OUTPUT_DIR [--width L] [--step NAME]

Reads the fluid particles of one step of OUTPUT_DIR/fields.h5 (the last by default) and prints
the centre-line error and the L2 error over all fluid particles, both relative to u_max, against
u(y, t) = F/(2 nu) y (L - y) - sum_n 4 F L^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi y / L) exp(-(2n+1)^2 pi^2 nu t / L^2)
with F and nu read from the options stored in the file. The walls are at y = 0 and y = L.
"""
import argparse
import json
import sys

import h5py
import numpy as np


def options_of(f):
    text = f.attrs["options"]
    text = text.decode() if isinstance(text, bytes) else text
    opts = {}
    for line in text.splitlines():
        name, _, value = line.partition(" ")
        opts[name] = value
    return opts


def analytic(y, t, F, nu, L, terms=200):
    u = F / (2 * nu) * y * (L - y)
    if np.isfinite(t):
        for n in range(terms):
            k = 2 * n + 1
            u -= 4 * F * L**2 / (nu * np.pi**3 * k**3) * np.sin(k * np.pi * y / L) * np.exp(-k**2 * np.pi**2 * nu * t / L**2)
    return u


def errors(output_dir, width=None, step=None, steady=False):
    with h5py.File(f"{output_dir}/fields.h5", "r") as f:
        opts = options_of(f)
        name = step or sorted(f["steps"].keys())[-1]
        g = f["steps"][name]
        fluid = g["kind"][...] == 0
        y = g["position"][...][fluid, 1]
        u = g["velocity"][...][fluid, 0]
        t = float(g.attrs["time"])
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
        "time": t,
        "u_max_analytic": umax,
        "centre_error": float(np.max(np.abs(u[centre] - exact[centre])) / umax) if centre.any() else float("nan"),
        "l2_error": float(np.sqrt(np.mean((u - exact) ** 2)) / umax),
        "linf_error": float(np.max(np.abs(u - exact)) / umax),
        "particles": int(fluid.sum()),
    }


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("output_dir")
    p.add_argument("--width", type=float)
    p.add_argument("--step")
    p.add_argument("--steady", action="store_true", help="compare with the steady profile instead of the series")
    a = p.parse_args()
    print(json.dumps(errors(a.output_dir, a.width, a.step, a.steady), indent=1))
    sys.exit(0)
