#!/usr/bin/env python3
"""Front position of a dam break (2D, or 3D with the column across the tank) against Koshizuka & Oka (1996) and Martin & Moyce (1952).

  /usr/bin/python3 tools/dam_break_front.py OUTPUT_DIR [--width A]

Z = x_front / a against T = t sqrt(2 g / a), a the column width (from -fluid_box_0), x_front the
largest x of a fluid particle that has at least 3 fluid neighbours' worth of density (rho > 0.3 rho0,
so a lone droplet ahead of the front does not count). Prints the error at every Koshizuka & Oka
point with T <= 3 (data: benchmarks.md 6.2), and at the same T against Koshizuka & Oka's own MPS
computation (ko_mps, error_mps) and against the band spanned by the three experimental series, K&O
and Martin & Moyce with a = 2.25 in and 1.125 in (error_band: 0 inside the band; the MM series start
at T = 0.83). Data as digitised in PySPH (pysph/examples/db_exp_data.py, benchmarks.md 6.2).
Volume: the particle count, and the largest change since t = 0 of the mean summation density of
  - the particles off the free surface ("bulk"): it also drifts without any compression, because
    the second layer (rho 0.98 rho0 on a lattice, truncated support) grows in share as the fluid
    spreads into a thin tongue;
  - the particles with no free-surface particle within the kernel support ("interior"): their
    summation density measures compression, so a change of it is a change -drho/rho of the fluid's
    volume.
"""
import argparse
import json

import h5py
import numpy as np

KO = [(0, 1.000), (0.381, 1.111), (0.769, 1.252), (1.153, 1.505), (1.537, 1.892), (1.935, 2.241),
      (2.323, 2.615), (2.719, 3.003), (3.096, 3.624)]
# Koshizuka & Oka's MPS computation of the same experiment
KO_MPS = [(0.000, 1.002), (0.227, 1.019), (0.416, 1.091), (0.591, 1.205), (0.778, 1.351), (0.958, 1.512),
          (1.095, 1.637), (1.226, 1.771), (1.381, 1.931), (1.536, 2.100), (1.684, 2.268), (1.858, 2.480),
          (2.043, 2.707), (2.278, 3.004), (2.451, 3.251), (2.604, 3.481), (2.752, 3.700), (2.943, 3.997)]
# Martin & Moyce, n^2 = 2, a = 2.25 in and a = 1.125 in (as far as T = 3.6)
MM_225 = [(0.832, 1.217), (1.219, 1.474), (1.997, 2.292), (2.547, 2.995), (3.345, 4.134)]
MM_1125 = [(0.849, 1.245), (1.212, 1.443), (1.602, 1.884), (2.283, 2.689), (2.950, 3.728), (3.598, 4.528)]


def interp(series, T):
    ts, zs = zip(*series)
    return float(np.interp(T, ts, zs)) if ts[0] <= T <= ts[-1] else None


def front_history(output_dir):
    with h5py.File(f"{output_dir}/fields.h5", "r") as f:
        text = f.attrs["options"]
        text = text.decode() if isinstance(text, bytes) else text
        opts = dict(line.partition(" ")[::2] for line in text.splitlines())
        box = [float(v) for v in opts["-fluid_box_0"].split(",")]
        # 2D: x0,y0,x1,y1; 3D: x0,y0,z0,x1,y1,z1 (gravity along the last axis in either)
        a = box[len(box) // 2] - box[0]
        g, rho0 = abs(float(opts["-gravity"].split(",")[-1])), float(opts["-rho"])
        dx = float(opts["-dx"])
        support = float(opts.get("-h_over_dx", "1.5")) * dx * float(opts.get("-kernel_support", "2"))
        times, fronts, counts, bulk, interior = [], [], [], [], []
        for name in sorted(f["steps"].keys()):
            s = f["steps"][name]
            fluid = (s["kind"][...] == 0) & (s["density"][...] > 0.3 * rho0)
            times.append(float(s.attrs["time"]))
            fronts.append(s["position"][...][fluid, 0].max() - box[0])
            counts.append(int((s["kind"][...] == 0).sum()))
            inner = (s["kind"][...] == 0) & (s["free_surface"][...] < 0.5)
            bulk.append(float(s["density"][...][inner].mean()))
            interior.append(float(s["density"][...][full_support(s, support)].mean()))
    return a, g, np.array(times), np.array(fronts), np.array(counts), np.array(bulk), np.array(interior)


def full_support(s, support):
    """Fluid particles with no free-surface particle within the kernel support: their summation
    density measures compression; next to the surface it is low from the missing neighbours."""
    fluid = s["kind"][...] == 0
    x = s["position"][...][fluid]
    surface = x[s["free_surface"][...][fluid] > 0.5]
    keep = np.ones(len(x), dtype=bool)
    for chunk in range(0, len(x), 2048):
        d2 = ((x[chunk:chunk + 2048, None, :] - surface[None, :, :]) ** 2).sum(axis=2)
        keep[chunk:chunk + 2048] = d2.min(axis=1) >= support**2
    mask = np.zeros(len(fluid), dtype=bool)
    mask[np.flatnonzero(fluid)[keep]] = True
    return mask


def compare(output_dir, t_max=3.0):
    a, g, t, x, counts, bulk, interior = front_history(output_dir)
    T, Z = t * np.sqrt(2 * g / a), x / a
    rows = []
    for Tk, Zk in KO:
        if Tk > t_max or Tk > T.max():
            continue
        z = float(np.interp(Tk, T, Z))
        band = [v for v in (Zk, interp(MM_225, Tk), interp(MM_1125, Tk)) if v is not None]
        lo, hi = min(band), max(band)
        z_mps = interp(KO_MPS, Tk)
        rows.append({"T": Tk, "Z_ko": Zk, "Z": z, "error": z / Zk - 1, "Z_mps": z_mps,
                     "error_mps": z / z_mps - 1, "band": [lo, hi],
                     "error_band": z / hi - 1 if z > hi else (z / lo - 1 if z < lo else 0.0)})
    return {"points": rows, "max_abs_error": max(abs(r["error"]) for r in rows),
            "particles_first": int(counts[0]), "particles_last": int(counts[-1]),
            "max_bulk_volume_change": float(np.max(np.abs(bulk[0] / bulk - 1))),
            "max_interior_volume_change": float(np.max(np.abs(interior[0] / interior - 1)))}


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("output_dir")
    p.add_argument("--t-max", type=float, default=3.0)
    args = p.parse_args()
    print(json.dumps(compare(args.output_dir, args.t_max), indent=1))
