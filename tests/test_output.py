"""Output contract: fields.h5 and fields.xmf agree (every dataset the XDMF references exists with the
right shape and type), the options in effect are stored, and 1-rank and 2-rank outputs are identical
after sorting by id (positions, velocities, kinds exactly; summation density to 1e-12)."""
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib

SCENES = {
    "2d": ["-dim", "2", "-dx", "0.01", "-domain_lo", "-0.05,-0.05", "-domain_hi", "0.65,0.65", "-wall_box_0",
           "0,0,0.6,0.6", "-wall_box_0_faces", "xlo,xhi,ylo", "-fluid_box_0", "0.1,0.05,0.4,0.3", "-motion",
           "rotation", "-motion_center", "0.3,0.3", "-motion_omega", "3", "-repartition_threshold", "1.05"],
    "3d": ["-dim", "3", "-dx", "0.02", "-domain_lo", "-0.06,-0.06,-0.06", "-domain_hi", "0.66,0.66,0.46",
           "-wall_box_0", "0,0,0,0.6,0.6,0.4", "-fluid_box_0", "0.1,0.1,0.04,0.4,0.3,0.3", "-motion", "rotation",
           "-motion_center", "0.3,0.3,0", "-motion_omega", "3", "-repartition_threshold", "1.05"],
}
TIME = ["-t_end", "0.1", "-dt", "0.005", "-output_interval", "0.025"]


def check_contract(out, results, tag):
    with h5py.File(os.path.join(out, "fields.h5"), "r") as f:
        options = f.attrs["options"]
        options = options.decode() if isinstance(options, bytes) else options
        results.append((f"{tag}: options attribute holds every option in effect",
                        "-dx " in options and "-motion rotation" in options and "-output_interval" in options))
        results.append((f"{tag}: dim attribute", int(f.attrs["dim"]) == (2 if tag.startswith("2d") else 3)))
        names = sorted(f["steps"].keys())
        results.append((f"{tag}: 5 outputs at t = 0, 0.025, ..., 0.1", len(names) == 5))
        times = [float(f["steps"][n].attrs["time"]) for n in names]
        results.append((f"{tag}: output times", np.allclose(times, [0, 0.025, 0.05, 0.075, 0.1])))
        ok, n_items = True, 0
        for file_name, path, dims, number_type, precision in lib.xdmf_items(out):
            n_items += 1
            ok = ok and file_name == "fields.h5" and path in f
            if not ok:
                break
            d = f[path]
            kind = "Int" if d.dtype.kind == "i" else "Float"
            ok = ok and d.shape == dims and kind == number_type and d.dtype.itemsize == precision
        results.append((f"{tag}: every XDMF DataItem exists in fields.h5 with its shape and type ({n_items})",
                        ok and n_items > 0))
        last = f["steps"][names[-1]]
        n = last["id"].shape[0]
        expected = {"position": (n, 3), "velocity": (n, 3), "pressure": (n,), "density": (n,), "viscosity": (n,),
                    "shear_rate": (n,), "kind": (n,), "id": (n,), "rank": (n,)}
        results.append((f"{tag}: contract datasets and types",
                        all(k in last and last[k].shape == s for k, s in expected.items())
                        and last["kind"].dtype == np.int32 and last["id"].dtype == np.int64
                        and last["rank"].dtype == np.int32 and last["position"].dtype == np.float64))
        ids = last["id"][...]
        results.append((f"{tag}: ids unique", len(np.unique(ids)) == n))


def main():
    results = []
    for dim, scene in SCENES.items():
        outs = {}
        for ranks in (1, 2):
            out = lib.scratch(f"output_{dim}_{ranks}")
            lib.run(scene + TIME + ["-output_dir", out], ranks=ranks)
            check_contract(out, results, f"{dim} np{ranks}")
            outs[ranks] = out
        a, b = lib.read_step(outs[1]), lib.read_step(outs[2])
        results.append((f"{dim}: same ids on 1 and 2 ranks", np.array_equal(a["id"], b["id"])))
        for key in ("position", "velocity", "kind"):
            results.append((f"{dim}: {key} identical on 1 and 2 ranks", np.array_equal(a[key], b[key])))
        rel = np.max(np.abs(a["density"] - b["density"]) / np.abs(a["density"]))
        results.append((f"{dim}: density equal on 1 and 2 ranks to 1e-12 (max rel {rel:.1e})", rel < 1e-12))
        results.append((f"{dim}: the 2-rank run used both ranks", set(np.unique(b["rank"])) == {0, 1}))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
