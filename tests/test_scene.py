"""Scene primitives: lattice fluid blocks, containers of wall layers (open faces, structure kind), solid
blocks, the scene rotation (2D about z, 3D about any axis) checked against numpy, and the import of
a particle file in the output layout reproducing the particles exactly."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib


def rotation_matrix(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.radians(degrees)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k


def lattice(lo, hi, dx):
    axes = [lo[a] + (np.arange(int(round((hi[a] - lo[a]) / dx))) + 0.5) * dx for a in range(len(lo))]
    grid = np.meshgrid(*axes[::-1], indexing="ij")[::-1]  # x fastest, as the generator numbers them
    pts = np.stack([g.ravel() for g in grid], axis=1)
    return np.hstack([pts, np.zeros((len(pts), 3 - pts.shape[1]))])


def main():
    results = []
    run0 = ["-t_end", "0", "-dt", "0.01"]
    # 1. 2D rotation about a point
    out = lib.scratch("scene_rot2d")
    lib.run(["-dim", "2", "-dx", "0.01", "-domain_lo", "-0.2,-0.2", "-domain_hi", "0.3,0.3", "-fluid_box_0",
             "0,0,0.1,0.05", "-scene_rotate_deg", "30", "-scene_rotate_origin", "0.02,0.01", "-output_dir", out]
            + run0, ranks=2)
    d = lib.read_step(out)
    expected = (lattice([0, 0], [0.1, 0.05], 0.01) - [0.02, 0.01, 0]) @ rotation_matrix([0, 0, 1], 30).T \
        + [0.02, 0.01, 0]
    results.append(("2D: 50 particles, ids 0..49", np.array_equal(d["id"], np.arange(50))))
    results.append(("2D rotation by 30 deg about (0.02, 0.01) matches numpy to 1e-14",
                    np.abs(d["position"] - expected).max() < 1e-14))
    # 2. import of that output reproduces it
    out2 = lib.scratch("scene_import")
    lib.run(["-dim", "2", "-dx", "0.01", "-domain_lo", "-0.2,-0.2", "-domain_hi", "0.3,0.3", "-scene_file",
             os.path.join(out, "fields.h5"), "-output_dir", out2] + run0, ranks=1)
    e = lib.read_step(out2)
    results.append(("import: ids, kinds and positions identical",
                    all(np.array_equal(d[k], e[k]) for k in ("id", "kind", "position"))))
    # 3. 3D rotation about an axis, tank with a structure wall and a solid block
    out3 = lib.scratch("scene_3d")
    lib.run(["-dim", "3", "-dx", "0.02", "-domain_lo", "-1,-1,-1", "-domain_hi", "1,1,1", "-fluid_box_0",
             "0,0,0,0.2,0.1,0.06", "-scene_rotate_deg", "-40", "-scene_rotate_origin", "0,0,0",
             "-scene_rotate_axis", "0,1,0", "-output_dir", out3] + run0, ranks=2)
    d3 = lib.read_step(out3)
    expected = lattice([0, 0, 0], [0.2, 0.1, 0.06], 0.02) @ rotation_matrix([0, 1, 0], -40).T
    results.append(("3D rotation by -40 deg about y matches numpy to 1e-14",
                    len(d3["id"]) == 150 and np.abs(d3["position"] - expected).max() < 1e-14))
    out4 = lib.scratch("scene_kinds")
    lib.run(["-dim", "2", "-dx", "0.01", "-domain_lo", "-0.1,-0.1", "-domain_hi", "1.1,1.1", "-wall_box_0",
             "0,0,1,0.5", "-wall_box_0_faces", "xlo,xhi,ylo", "-wall_box_0_layers", "2", "-wall_box_1",
             "0,0,1,0.5", "-wall_box_1_faces", "yhi", "-wall_box_1_layers", "1", "-wall_box_1_kind", "structure",
             "-solid_box_0", "0.4,0,0.6,0.1", "-fluid_box_0", "0,0.1,0.4,0.3", "-output_dir", out4] + run0, ranks=2)
    k = lib.read_step(out4)["kind"]
    # container: bottom 104 x 2, sides 2 x 50 x 2; lid: one layer of 100; solid 20 x 10; fluid 40 x 20
    counts = (np.sum(k == 0), np.sum(k == 1), np.sum(k == 2))
    results.append((f"kinds: fluid/wall/structure counts {counts}", counts == (800, 104 * 2 + 2 * 2 * 50 + 200, 100)))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
