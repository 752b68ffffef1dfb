"""Single fluid particles next to walls, with no fluid neighbour (spray over a wall; docs/theory.md 9.3
"Droplets"). 2D, dx 1 cm, dt 1 ms, 1 rank, a floor (faces at y = 0) and a side wall (face at x = 0):
 - a droplet released at rest 1.5 dx above the floor, within the kernel support of its wall particles,
   falls freely: v_y = -g t within 1e-9 m/s at every output before it reaches the floor (the wall rule
   held it in the air before: v_y = 0 at every step);
 - it comes to rest on the floor, within contact distance (0.5 dx) of the face and not below 0.4 dx,
   with |v| <= 1e-12 m/s from then on;
 - a droplet released 1 dx beside the side wall, high above the floor, falls along it: v_y within 0.1 %
   of -g t (the no-slip wall's viscous term, water's nu = 1e-6 m2/s, still acts through the kernel:
   5.6e-5 m/s after 0.05 s) and v_x = 0 within 1e-9 m/s;
 - a droplet released resting on the floor (0.5 dx above the face) stays there (height within 0.1 dx,
   |v| <= 1e-12 m/s at the end)."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib

DX, DT, G = 0.01, 1e-3, 9.81
SCENE = ["-dim", "2", "-dx", str(DX), "-dt", str(DT), "-domain_lo", "-0.04,-0.04", "-domain_hi", "0.24,0.34",
         "-wall_box_0", "0,0,0.2,0.3", "-wall_box_0_faces", "xlo,ylo", "-output_interval", "0.01",
         "-log_interval", "1000"]


def run(fluid_box, t_end):
    out = lib.scratch("droplet")
    lib.run(SCENE + ["-fluid_box_0", fluid_box, "-t_end", str(t_end), "-output_dir", out], ranks=1)
    history = []
    for name in lib.steps(out):
        step = lib.read_step(out, name)
        fluid = step["kind"] == 0
        history.append((float(step["attrs"]["time"]), step["position"][fluid][0], step["velocity"][fluid][0]))
    return history


def main():
    results = []
    # centre at (0.105, 0.015): 1.5 dx above the floor face, its wall particles within the support (3 dx)
    falling = run("0.1,0.01,0.11,0.02", 0.1)
    free = [(t, v) for t, x, v in falling if 0 < t and x[1] > 0.5 * DX + 1e-9 and abs(v[1]) > 0]
    error = max(abs(v[1] + G * t) for t, v in free) if free else float("inf")
    results.append((f"droplet 1.5 dx above the floor falls freely: {len(free)} outputs, largest |v_y + g t| "
                    f"{error:.1e} m/s (<= 1e-9)", len(free) >= 3 and error <= 1e-9))
    landed = [(t, x, v) for t, x, v in falling if t >= 0.07]
    heights = [x[1] / DX for _, x, _ in landed]
    speeds = [float(np.linalg.norm(v)) for _, _, v in landed]
    results.append((f"it rests on the floor from t = 0.07 s: height {min(heights):.3f}-{max(heights):.3f} dx "
                    f"(0.4-0.5 dx), largest speed {max(speeds):.1e} m/s (<= 1e-12)",
                    0.4 <= min(heights) and max(heights) <= 0.5 and max(speeds) <= 1e-12))
    # centre at (0.01, 0.205): 1 dx from the side wall's face, 20 dx above the floor
    beside = run("0.005,0.2,0.015,0.21", 0.05)
    error_y = max(abs(v[1] + G * t) / (G * t) for t, _, v in beside if t > 0)
    error_x = max(abs(v[0]) for _, _, v in beside)
    results.append((f"droplet beside the side wall falls along it: largest |v_y + g t| / (g t) {error_y:.1e} "
                    f"(<= 1e-3), |v_x| {error_x:.1e} m/s (<= 1e-9)", error_y <= 1e-3 and error_x <= 1e-9))
    # centre at (0.105, 0.005): resting on the floor
    resting = run("0.1,0,0.11,0.01", 0.05)
    drift = max(abs(x[1] - 0.5 * DX) for _, x, _ in resting) / DX
    speed = float(np.linalg.norm(resting[-1][2]))
    results.append((f"droplet resting on the floor stays: height within {drift:.3f} dx of 0.5 dx (<= 0.1), "
                    f"final speed {speed:.1e} m/s (<= 1e-12)", drift <= 0.1 and speed <= 1e-12))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
