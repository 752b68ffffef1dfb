"""Bad input: each case stops with one clear line ("granular_isph: error: ..." naming the option and
what is allowed) and a non-zero exit, and leaves the files of an earlier run untouched. Options of the
solvers that PETSc reads only at the first preconditioner set-up (-visc_sub_pc_type of bjacobi) are
accepted, and a misspelt one stops the run after its first step."""
import hashlib
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib

GOOD = ["-dim", "2", "-dx", "0.02", "-domain_lo", "0,0", "-domain_hi", "1,1", "-fluid_box_0", "0.2,0.2,0.6,0.6",
        "-t_end", "0.02", "-dt", "0.01"]

# a 3D pipe: fluid cylinder of radius 0.1 m along x in a wall cylinder
PIPE = ["-dim", "3", "-dx", "0.02", "-domain_lo", "0,0,0", "-domain_hi", "1,1,1", "-t_end", "0.02", "-dt", "0.01",
        "-fluid_cylinder_0", "0.2,0.5,0.5,0.6,0.5,0.5", "-fluid_cylinder_0_radius", "0.1",
        "-wall_cylinder_0", "0.2,0.5,0.5,0.6,0.5,0.5", "-wall_cylinder_0_radius", "0.1"]


def replace(options, name, value):
    out = list(options)
    out[out.index(name) + 1] = value
    return out


def tree_digest(path):
    digest = {}
    for root, _, files in os.walk(path):
        for name in files:
            full = os.path.join(root, name)
            with open(full, "rb") as f:
                digest[full] = (hashlib.sha256(f.read()).hexdigest(), os.stat(full).st_mtime_ns)
    return digest


def main():
    out = lib.scratch("bad_input")
    lib.run(GOOD + ["-output_dir", out], ranks=1)
    before = tree_digest(out)
    not_hdf5 = os.path.join(out, "steps.csv")
    malformed = os.path.join(lib.scratch("bad_input_file"), "case.opts")
    with open(malformed, "w") as f:
        f.write("-dim 2   # a comment\ndx 0.01\n")
    cases = [
        ("negative dx", replace(GOOD, "-dx", "-0.01"), "-dx"),
        ("dim 4", replace(GOOD, "-dim", "4"), "-dim"),
        ("unknown rheology", GOOD + ["-rheology", "sand"], "-rheology"),
        ("unknown kernel", GOOD + ["-kernel", "gaussian"], "-kernel"),
        ("flume angle out of range", ["-dim", "2", "-dx", "0.05", "-flume_angle", "95", "-t_end", "0.01"], "-flume_angle"),
        ("flume with -gravity", ["-dim", "2", "-dx", "0.02", "-flume_angle", "45", "-gravity", "0,-9.81", "-t_end", "0.01"],
         "-gravity"),
        ("mu_d below mu_s", GOOD + ["-rheology", "mu_i", "-mu_s", "0.5", "-mu_d", "0.3"], "-mu_d"),
        ("negative viscosity cap", GOOD + ["-rheology", "bingham", "-nu_max", "-1"], "-nu_max"),
        ("option of another rheology", GOOD + ["-rheology", "newtonian", "-yield_stress", "50"], "-yield_stress"),
        ("Picard iterations < 1", GOOD + ["-rheology", "mu_i", "-visc_picard_max_it", "0"], "-visc_picard_max_it"),
        ("negative wall-clock budget", GOOD + ["-wall_time_limit", "-1"], "-wall_time_limit"),
        ("link distance beyond the support", GOOD + ["-free_surface_link_distance", "5"],
         "-free_surface_link_distance"),
        ("box outside the domain", replace(GOOD, "-fluid_box_0", "0.5,0.5,1.5,0.9"), "-fluid_box_0"),
        ("box with hi < lo", replace(GOOD, "-fluid_box_0", "0.6,0.2,0.2,0.6"), "-fluid_box_0"),
        ("wall layers outside the domain", GOOD + ["-wall_box_0", "0,0,1,1"], "-wall_box_0"),
        ("unknown wall face", GOOD + ["-wall_box_0", "0.1,0.1,0.9,0.9", "-wall_box_0_faces", "top"],
         "-wall_box_0_faces"),
        ("missing restart file", GOOD + ["-restart", "/nonexistent/checkpoint.h5"], "-restart"),
        ("restart file that is not HDF5", GOOD + ["-restart", not_hdf5], not_hdf5),
        ("unreadable options file", GOOD + ["-options_file", "/nonexistent/case.opts"], "-options_file"),
        ("options file with a line that is not an option", GOOD + ["-options_file", malformed], "line 2"),
        ("misspelt option", GOOD + ["-dtt", "0.001"], "-dtt"),
        ("option of a model not in use", GOOD + ["-motion_omega", "3"], "-motion_omega"),
        ("gravity with 3 values in 2D", GOOD + ["-gravity", "0,-9.81,0"], "-gravity"),
        ("negative end time", replace(GOOD, "-t_end", "-1"), "-t_end"),
        ("periodic with the wrong count", GOOD + ["-periodic", "1"], "-periodic"),
        ("periodic period below 3 supports", replace(replace(GOOD, "-domain_hi", "0.1,1"), "-fluid_box_0", "0,0.2,0.1,0.6")
         + ["-periodic", "1,0"],
         "-periodic"),
        ("non-numeric dx", replace(GOOD, "-dx", "fine"), "-dx"),
        ("overlapping primitives", GOOD + ["-solid_box_0", "0.3,0.3,0.5,0.5"], "overlap"),
        ("cylinder in 2D", GOOD + ["-fluid_cylinder_0", "0.2,0.2,0,0.6,0.2,0", "-fluid_cylinder_0_radius", "0.1"],
         "-dim 3"),
        ("negative cylinder radius", replace(PIPE, "-fluid_cylinder_0_radius", "-0.1"), "-fluid_cylinder_0_radius"),
        ("cylinder without a radius", PIPE[:-2], "-wall_cylinder_0_radius"),
        ("cylinder with a zero axis", replace(PIPE, "-wall_cylinder_0", "0.2,0.5,0.5,0.2,0.5,0.5"), "zero axis"),
        ("cylinder with an oblique axis", replace(PIPE, "-fluid_cylinder_0", "0.2,0.5,0.5,0.6,0.6,0.5"),
         "-fluid_cylinder_0"),
        ("cylinder with 5 values", replace(PIPE, "-fluid_cylinder_0", "0.2,0.5,0.5,0.6,0.5"), "-fluid_cylinder_0"),
        ("pipe wall layers outside the domain", replace(PIPE, "-wall_cylinder_0_radius", "0.48"), "-wall_cylinder_0"),
        ("cylinder wall layers 0", PIPE + ["-wall_cylinder_0_layers", "0"], "-wall_cylinder_0_layers"),
        ("unknown cylinder lattice", PIPE + ["-cylinder_lattice", "hexagonal"], "-cylinder_lattice"),
        ("fluid cylinder inside a fluid box", PIPE + ["-fluid_box_0", "0.3,0.3,0.3,0.7,0.7,0.7"], "overlap"),
    ]
    results = []
    for name, options, must_name in cases:
        proc = lib.run(options + ["-output_dir", out], ranks=0, check=False)
        lines = [l for l in proc.stderr.splitlines() if l.strip()]
        one_line = len(lines) == 1 and lines[0].startswith("granular_isph: error: ")
        names_option = bool(lines) and must_name in lines[0]
        ok = proc.returncode != 0 and one_line and names_option
        results.append((f"{name}: exit {proc.returncode}, '{lines[0] if lines else proc.stderr.strip()[:200]}'", ok))
    # on 2 ranks the line is printed once, not once per rank
    proc = lib.run(replace(GOOD, "-dx", "-0.01") + ["-output_dir", out], ranks=2, check=False)
    ours = [l for l in proc.stderr.splitlines() if l.startswith("granular_isph: error:")]
    results.append(("2 ranks: one error line and a non-zero exit", proc.returncode != 0 and len(ours) == 1))
    results.append(("no file of the earlier run changed", tree_digest(out) == before))
    # the inner solvers' options of a composite preconditioner, which PETSc reads only at its set-up in
    # the first solve: accepted when right, and a misspelt one is still an error (after the first step)
    sub = ["-visc_pc_type", "bjacobi", "-visc_jacobi_margin", "0"]
    proc = lib.run(GOOD + sub + ["-visc_sub_pc_type", "sor", "-output_dir", lib.scratch("sub_pc")], ranks=2,
                   check=False)
    results.append((f"-visc_pc_type bjacobi -visc_sub_pc_type sor runs: exit {proc.returncode}", proc.returncode == 0))
    proc = lib.run(GOOD + sub + ["-visc_sub_pc_tipe", "sor", "-output_dir", lib.scratch("sub_pc_typo")], ranks=2,
                   check=False)
    ours = [l for l in proc.stderr.splitlines() if l.startswith("granular_isph: error:")]
    results.append((f"misspelt -visc_sub_pc_tipe: exit {proc.returncode}, '{ours[0][:80] if ours else ''}'",
                    proc.returncode == 1 and len(ours) == 1 and "-visc_sub_pc_tipe" in ours[0]))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
