#!/usr/bin/env python3
"""Momentum balance of the sand in a flume run (issue 5 item 3), along the slope (x in the flume frame).

  /usr/bin/python3 tools/flume_momentum.py OUTPUT_DIR [--csv FILE]

Over each interval between two outputs (t_{k-1}, t_k], reported at its end t_k:
    F_probe  ?=  M g_x - F_friction - [P_x(t_k) - P_x(t_{k-1}) + P_out] / (t_k - t_{k-1})
with M the sand mass (particles present times the lattice mass rho dx^dim; the mean of the two ends),
g_x = g sin(theta) the gravity along the slope, F_friction the x-force of the sand on the bed, back wall
and side walls through the viscous wall terms (output field wall_force of the wall particles, run with
-output_wall_force: the mean force since the previous output), P_x the sand's momentum along the
slope, P_out the momentum at t_{k-1} of the particles that left the domain by t_k, and F_probe the
probe force on the end wall (probes/flume_wall.csv, every step) averaged over the interval. Every term
is a mean over the same interval, so the balance is exact in time; the discrepancy (relative to
M g_x) is what the terms leave out: the pressure on the back wall before the sand leaves it, the
non-penetration guard at walls. Per metre of width in 2D.

Also reported: `guard`, the x-force of the non-penetration guard on the walls (steps.csv contact_fx,
averaged over the interval): momentum the guard takes from the sand, which no pressure probe can see;
`struct_visc`, the viscous x-force on the structure (wall_force of the structure particles). And, over
the window --window T0,T1 (default: the first probe force above 1 % of M g_x to the last output), the
impulse balance
    int F_probe dt  ?=  int (M g_x - F_friction) dt - [P_x(T1) - P_x(T0)] - P_out,
with the guard's and the structure's viscous impulse beside it.
"""
import argparse
import csv
import os

import h5py
import numpy as np
from gisph_h5 import options_of


def _span_mean(times, values, t0, t1):
    """Time average of a per-step series over (t0, t1]: each step's value weighted by its dt."""
    times, values = np.asarray(times), np.asarray(values)
    inside = (times > t0) & (times <= t1)
    if not inside.any():
        return float(np.interp(0.5 * (t0 + t1), times, values))
    dt = np.diff(np.concatenate(([t0], times[inside])))
    return float((values[inside] * dt).sum() / dt.sum())


def read_run(output_dir):
    """gx, the particle mass, one record per output (time, sand mass and x-momentum, the x-momentum of
    each sand particle by id, the viscous x-force on the walls and on the structure: nan without
    -output_wall_force), and the probe and steps.csv tables of a flume run."""
    with h5py.File(os.path.join(output_dir, "fields.h5"), "r") as f:
        opts = options_of(f)
        gx = float(opts["-gravity"].split(",")[0])
        # every particle has the lattice mass rho dx^dim (Config::particleMass)
        m0 = float(opts["-rho"]) * float(opts["-dx"]) ** int(opts["-dim"])
        rows = []
        for name in sorted(f["steps"].keys()):
            g = f["steps"][name]
            kind = g["kind"][...]
            sand = kind == 0
            v = g["velocity"][...]
            wf = g["wall_force"][...] if "wall_force" in g else None
            rows.append({"time": float(g.attrs["time"]), "mass": m0 * float(sand.sum()),
                         "momentum": m0 * float(v[sand, 0].sum()),
                         "ids": dict(zip(g["id"][...][sand].tolist(), (m0 * v[sand, 0]).tolist())),
                         "friction": float(wf[kind == 1, 0].sum()) if wf is not None else np.nan,
                         "struct_visc": float(wf[kind == 2, 0].sum()) if wf is not None else np.nan})
    probe = np.genfromtxt(os.path.join(output_dir, "probes", "flume_wall.csv"), delimiter=",", names=True)
    steps = np.genfromtxt(os.path.join(output_dir, "steps.csv"), delimiter=",", names=True)
    return gx, m0, rows, probe, steps


def balance(output_dir):
    gx, _, rows, probe, steps = read_run(output_dir)
    guard_x = steps["contact_fx"] if "contact_fx" in steps.dtype.names else np.zeros(len(steps))
    t = np.array([r["time"] for r in rows])
    out = []
    for k in range(1, len(rows)):
        span = t[k] - t[k - 1]
        outflow = sum(p for i, p in rows[k - 1]["ids"].items() if i not in rows[k]["ids"])
        dpdt = (rows[k]["momentum"] - rows[k - 1]["momentum"] + outflow) / span
        weight = 0.5 * (rows[k]["mass"] + rows[k - 1]["mass"]) * gx
        f_probe = _span_mean(probe["time"], probe["Fx"], t[k - 1], t[k])
        predicted = weight - rows[k]["friction"] - dpdt
        out.append({"time": t[k], "mass": rows[k]["mass"], "weight_x": weight, "friction_x": rows[k]["friction"],
                    "dPdt_x": dpdt, "probe_x": f_probe, "predicted_x": predicted,
                    "discrepancy": (f_probe - predicted) / weight,
                    "guard_x": _span_mean(steps["time"], guard_x, t[k - 1], t[k]),
                    "struct_visc_x": rows[k]["struct_visc"]})
    return out


def impulse_window(output_dir, window=None):
    """The impulse balance over a window of output times (see the module docstring)."""
    gx, m0, rows, probe, steps = read_run(output_dir)
    # without -output_wall_force the viscous wall impulses count as 0
    outs = [(r["time"], r["ids"], float(np.nan_to_num(r["friction"])), float(np.nan_to_num(r["struct_visc"])))
            for r in rows]
    t = np.array([o[0] for o in outs])
    if window is None:
        weight0 = len(outs[0][1]) * m0 * gx
        hit = probe["time"][probe["Fx"] > 0.01 * weight0]
        window = (float(hit[0]) if len(hit) else t[0], float(t[-1]))
    k0 = int(np.searchsorted(t, window[0] - 1e-12))
    k1 = int(np.searchsorted(t, window[1] + 1e-12)) - 1
    t0, t1 = t[k0], t[k1]
    gravity = friction = struct_visc = outflow = 0.0
    for k in range(k0, k1):
        span = t[k + 1] - t[k]
        gravity += 0.5 * span * (len(outs[k][1]) + len(outs[k + 1][1])) * m0 * gx
        # wall_force is the mean force over the interval that ends at the output
        friction += span * outs[k + 1][2]
        struct_visc += span * outs[k + 1][3]
        outflow += sum(p for i, p in outs[k][1].items() if i not in outs[k + 1][1])
    dP = sum(outs[k1][1].values()) - sum(outs[k0][1].values())
    inside = (probe["time"] > t0) & (probe["time"] <= t1)
    probe_impulse = float(np.trapz(probe["Fx"][inside], probe["time"][inside]))
    s_in = (steps["time"] > t0) & (steps["time"] <= t1)
    guard = float((steps["contact_fx"][s_in] * steps["dt"][s_in]).sum()) if "contact_fx" in steps.dtype.names else 0.0
    predicted = gravity - friction - dP - outflow
    return {"t0": t0, "t1": t1, "gravity": gravity, "friction": friction, "dP": dP, "outflow": outflow,
            "predicted": predicted, "probe": probe_impulse, "guard": guard, "struct_visc": struct_visc,
            "discrepancy": (probe_impulse - predicted) / predicted if predicted else float("nan")}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("output_dir")
    ap.add_argument("--csv")
    ap.add_argument("--window", help="T0,T1 [s]: the impulse balance over this window of output times")
    a = ap.parse_args()
    rows = balance(a.output_dir)
    print(f"{'t [s]':>7} {'M g_x':>9} {'friction':>9} {'dP/dt':>9} {'predicted':>10} {'probe':>9} {'discrepancy':>11}"
          f" {'guard':>9} {'struct_visc':>11}")
    for r in rows:
        print(f"{r['time']:7.3f} {r['weight_x']:9.2f} {r['friction_x']:9.2f} {r['dPdt_x']:9.2f} {r['predicted_x']:10.2f} "
              f"{r['probe_x']:9.2f} {100 * r['discrepancy']:10.2f} % {r['guard_x']:9.2f} {r['struct_visc_x']:11.2f}")
    w = impulse_window(a.output_dir, tuple(float(x) for x in a.window.split(",")) if a.window else None)
    print(f"impulse over [{w['t0']:.3f}, {w['t1']:.3f}] s [N s]: weight {w['gravity']:.2f} - friction {w['friction']:.2f}"
          f" - dP {w['dP']:.2f} - outflow {w['outflow']:.2f} = {w['predicted']:.2f}; probe {w['probe']:.2f}"
          f" ({100 * w['discrepancy']:+.1f} %); guard {w['guard']:.2f}, structure viscous {w['struct_visc']:.2f}")
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
