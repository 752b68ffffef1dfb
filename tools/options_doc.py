#!/usr/bin/python3
"""Writes docs/options.md from the -help output of granular_isph.

Usage:  /usr/bin/python3 tools/options_doc.py [--binary build/granular_isph] [--output docs/options.md]

Runs `<binary> -help` (no other option; it exits 0 and writes no file) and turns every block of the
help whose title line reads "granular_isph: <title>:" into one Markdown table with the columns
option | default | unit | meaning:

  * option   the option name; the numbered box options (-fluid_box_0, ...) are shown as <k>;
  * default  the default value PETSc prints ("formerly" value; 2. is shown as 2, TRUE as true);
  * unit     the text in square brackets in the help string ([-] means dimensionless); bracketed
             text that starts with a comma, such as the optional third component in "x,y[,z]", is
             part of the meaning, not a unit;
  * meaning  the help string without the unit.

PETSc prints only the first element of an array option whose value was not given, and -help runs
with the default -dim 2. The defaults of the array options and of the options whose default depends
on -dim therefore come from ARRAY_DEFAULTS / DIM_DEFAULTS below (read from src/config.cpp and
src/scene_options.cpp). The script checks each entry against what -help prints and stops when -help
shows an array option that has no entry, or an entry whose option -help no longer shows, so the
table cannot drift silently from the code.
"""

from gisph_env import mpi_env
import argparse
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

PREAMBLE = """\
## How options are given

* **Case files are PETSc options files.** One option per line, `-name value`; `#` starts a comment
  (a whole line or the rest of a line). Run a case with `-options_file case.opts`; see
  `input/default.opts` and `input/rotation_2d.opts`.
* **The command line overrides the case file** for options written after `-options_file`: PETSc
  applies the options in the order given and the last occurrence wins, so
  `mpirun -n 2 build/granular_isph -options_file input/default.opts -dx 0.005` runs with dx = 0.005 m,
  whereas an option written *before* `-options_file` is overridden by the file.
* **Numbered boxes.** The scene is built from box primitives `-fluid_box_<k>`, `-wall_box_<k>` and
  `-solid_box_<k>`, each family counted from 0 without gaps: `-fluid_box_0`, `-fluid_box_1`, ...
  (at most 64 per family). Reading of a family stops at the first number that is not given, so a box
  after a gap (for example `-fluid_box_2` without `-fluid_box_1`) is never read and the unused-option
  check below stops the run. The options of box k carry its number: `-fluid_box_<k>_velocity`,
  `-wall_box_<k>_layers`, `-wall_box_<k>_faces`, `-wall_box_<k>_kind`, `-solid_box_<k>_kind`.
* **Numbered cylinders (3D)** follow the same rule: `-fluid_cylinder_<k>`, `-wall_cylinder_<k>` (a
  pipe: radial wall layers outside the radius, open ends) and `-solid_cylinder_<k>` take the centres
  of their two end faces, `x0,y0,z0,x1,y1,z1`, which may differ in one coordinate only (the axis is
  parallel to x, y or z; `-scene_rotate_deg` turns it), and need `-<family>_cylinder_<k>_radius`.
* **Vectors are comma-separated, one value per direction:** `gx,gy` in 2D and `gx,gy,gz` in 3D
  (exactly `-dim` values; a box takes its lower corner then its upper corner, `xlo,ylo,xhi,yhi` or
  `xlo,ylo,zlo,xhi,yhi,zhi`). `-periodic` takes one boolean per direction, for example `1,0`.
  Booleans are `1`/`0`, `true`/`false`, `yes`/`no` or `on`/`off`. `-scene_rotate_axis` always has
  three components.
* **Wall faces are named** `xlo,xhi,ylo,yhi,zlo,zhi` (for example `-wall_box_0_faces xlo,xhi,ylo`
  for a tank open at the top), not `-x,+x,...`: PETSc would read a value that starts with `-` as
  the next option.
* **Options of a model that is not in use are an error.** After all options are read, any option
  that no part of the program read stops the run, before anything is written, with one line naming
  it (and the nearest option name when one is close, "did you mean -dt?"). This catches misspellings
  and options of a model the case does not use: `-motion_omega` without `-motion rotation`,
  `-motion_velocity` without `-motion uniform`, `-nu` with a rheology other than `newtonian`,
  `-scene_rotate_origin` with `-scene_rotate_deg 0`, `-scene_rotate_axis` in 2D. `-check_unused_options
  false` disables the check. `-help` lists every option, including these conditional ones. The
  options of the inner solvers that a composite preconditioner creates when it is first set up
  (`-visc_sub_pc_type` of `-visc_pc_type bjacobi` or `asm`, `-ppe_mg_levels_ksp_type` of `gamg`, and
  the `_fieldsplit_`, `_redundant_`, `_telescope_`, `_ksp_ksp_` and `_ksp_pc_` ones) are read by PETSc
  only in the first solve: they are checked after the first step instead (the run then stops after
  writing step 0).
* **PETSc's own options pass through**, for example `-log_view` (time per phase of the step) and
  `-info`; PETSc reads them itself. The solver options `-visc_ksp_*`, `-visc_pc_*`, `-ppe_ksp_*` and
  `-ppe_pc_*` are read by the PETSc solvers of the ISPH step: they pass through when that step runs
  (`-motion isph`); with a prescribed motion nothing reads them and the check stops the run.
  Their defaults are ours where PETSc's would not do: `-visc_ksp_type cg` (the viscous system is
  symmetric; GMRES for the full-stress system), `-ppe_ksp_type cg` or `gmres` (the consistent Laplacian
  is not symmetric near a free surface), BoomerAMG for both (the viscous components together by a block
  SSOR-CG where its matrix is diagonally dominant, `-visc_jacobi_margin`, and by Jacobi sweeps without a
  matrix where it is nearly the identity, as water's is, `-visc_matrix_free_margin`), and `-ppe_ksp_rtol 1e-6`
  (1e-8 before session 31), `-visc_ksp_rtol 1e-6` in a Newtonian scene and `1e-8` with any other
  rheology (docs/theory.md 9.1),
  each also accepting a residual below rtol times the size of the solution (docs/theory.md 9.8).
  `-options_left` is read by PETSc only when the program ends, so the check reports it as unused;
  give `-check_unused_options false` with it.
* **Units** are SI; `[-]` means dimensionless. In 2D, masses are per metre of depth.
"""

# Array options: PETSc's -help prints only their first element. Value: (default as documented,
# first element -help must print, or None where -help prints a placeholder for "not given").
ARRAY_DEFAULTS = {
    "-gravity": ("0,-9.81 (2D); 0,0,-9.81 (3D)", 0.0),
    "-motion_center": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-motion_velocity": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-domain_lo": ("particle bounds - (0.5 dx + 4 kernel supports)", None),
    "-domain_hi": ("particle bounds + (0.5 dx + 4 kernel supports)", None),
    "-periodic": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-fluid_box_0": ("none", None),
    "-fluid_box_0_velocity": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-wall_box_0": ("none", None),
    "-wall_box_0_velocity": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-solid_box_0_velocity": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-solid_box_0": ("none", None),
    "-fluid_cylinder_0": ("none", None),
    "-fluid_cylinder_0_velocity": ("0,0,0", 0.0),
    "-wall_cylinder_0": ("none", None),
    "-solid_cylinder_0": ("none", None),
    "-scene_rotate_origin": ("0,0 (2D); 0,0,0 (3D)", 0.0),
    "-scene_rotate_axis": ("0,0,1", 0.0),
}

# Scalar or string options whose default depends on -dim: (default as documented, what -help prints
# with the default -dim 2).
DIM_DEFAULTS = {
    "-wall_box_0_faces": ("xlo,xhi,ylo,yhi (2D); xlo,xhi,ylo,yhi,zlo,zhi (3D)", "xlo,xhi,ylo,yhi"),
}

TITLE = re.compile(r"^granular_isph: (.+):$")
# "  -check_unused_options: <TRUE : TRUE> help (None)" (booleans)
BOOL_LINE = re.compile(r"^  (-[A-Za-z0-9_]+): <([^>]*)> (.*)$")
# "  -dx <0.01 : 0.01>: help (None)" and "  -gravity <0.>: help (None)"
VALUE_LINE = re.compile(r"^  (-[A-Za-z0-9_]+) <([^>]*)>: (.*)$")
UNIT = re.compile(r"\s*\[(?!,)([^\]]*)\]")




def run_help(binary):
    proc = subprocess.run([binary, "-help"], env=mpi_env(), capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        sys.exit(f"options_doc: {binary} -help exited with {proc.returncode}:\n{proc.stderr[-2000:]}")
    return proc.stdout


def tidy_number(text):
    """PETSc prints integral reals as '2.'; show them as '2'."""
    return text[:-1] if re.fullmatch(r"-?\d+\.", text) else text


def parse_default(value):
    """(default text, is_array) from the <...> part of a -help line."""
    m = re.fullmatch(r"now (.*) : formerly (.*)", value)
    if m:
        return m.group(2).strip(), False
    m = re.fullmatch(r"(.*) : (.*)", value)
    if m:
        return m.group(2).strip(), False
    return value.strip(), True  # an array: PETSc printed its first element only


def parse(text):
    """[(title, [(option, default, is_array, help)])] for every granular_isph block of -help."""
    blocks, current = [], None
    for line in text.splitlines():
        m = TITLE.match(line)
        if m:
            current = (m.group(1), [])
            blocks.append(current)
            continue
        if current is None:
            continue
        if line.startswith("---"):
            current = None
            continue
        m = BOOL_LINE.match(line)
        if m:
            default = {"TRUE": "true", "FALSE": "false"}.get(m.group(2).split(" : ")[-1].strip())
            current[1].append((m.group(1), default, False, m.group(3)))
            continue
        m = VALUE_LINE.match(line)
        if m:
            default, is_array = parse_default(m.group(2))
            current[1].append((m.group(1), default, is_array, m.group(3)))
            continue
        if line.strip():
            sys.exit(f"options_doc: cannot parse this -help line:\n{line}")
    return blocks


def document_default(option, printed, is_array):
    if option in ARRAY_DEFAULTS:
        documented, first = ARRAY_DEFAULTS[option]
        if not is_array:
            sys.exit(f"options_doc: {option} is in ARRAY_DEFAULTS but -help prints it as a scalar")
        if first is not None and float(printed.split(",")[0]) != first:
            sys.exit(f"options_doc: -help prints {option} <{printed}>, ARRAY_DEFAULTS says {documented}")
        return documented
    if is_array:
        sys.exit(f"options_doc: {option} is an array option; add its full default to ARRAY_DEFAULTS")
    if option in DIM_DEFAULTS:
        documented, printed_2d = DIM_DEFAULTS[option]
        if printed != printed_2d:
            sys.exit(f"options_doc: -help prints {option} <{printed}>, DIM_DEFAULTS expects {printed_2d}")
        return documented
    if printed == "":
        return '"" (none)'
    return tidy_number(printed)


def cell(text):
    return text.replace("|", "\\|")


def render(blocks):
    seen = {option for _, rows in blocks for option, _, _, _ in rows}
    stale = sorted((set(ARRAY_DEFAULTS) | set(DIM_DEFAULTS)) - seen)
    if stale:
        sys.exit(f"options_doc: -help no longer shows {', '.join(stale)}; update ARRAY_DEFAULTS/DIM_DEFAULTS")
    out = [
        "# Options",
        "",
        "<!-- Generated by `/usr/bin/python3 tools/options_doc.py` from `build/granular_isph -help`. "
        "Do not edit by hand: edit the help strings in src/ (or the preamble in tools/options_doc.py) "
        "and run the script again. -->",
        "",
        "Generated by `/usr/bin/python3 tools/options_doc.py` from the output of "
        "`build/granular_isph -help`; do not edit by hand. Every option below is read by granular_isph "
        "itself; `build/granular_isph -help` prints the same list (for a vector option PETSc shows only "
        "its first component, so the full defaults of vector options below come from the source, checked "
        "by the script against -help).",
        "",
        PREAMBLE,
    ]
    for title, rows in blocks:
        out += [f"## {title[0].upper() + title[1:]}", "", "| option | default | unit | meaning |",
                "|---|---|---|---|"]
        for option, printed, is_array, help_text in rows:
            default = document_default(option, printed, is_array)
            help_text = re.sub(r"\s*\(None\)$", "", help_text)
            m = UNIT.search(help_text)
            unit = m.group(1) if m else ""
            meaning = UNIT.sub("", help_text, count=1) if m else help_text
            shown = option.replace("_box_0", "_box_<k>")
            out.append(f"| `{cell(shown)}` | `{cell(default)}` | {cell(unit)} | {cell(meaning.strip())} |")
        out.append("")
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--binary", default=os.path.join(ROOT, "build", "granular_isph"))
    parser.add_argument("--output", default=os.path.join(ROOT, "docs", "options.md"))
    args = parser.parse_args()
    blocks = parse(run_help(args.binary))
    if not blocks:
        sys.exit("options_doc: no 'granular_isph: ...:' block in the -help output")
    text = render(blocks)
    os.makedirs(os.path.dirname(args.output), exist_ok=True)
    with open(args.output + ".tmp", "w") as f:
        f.write(text)
    os.replace(args.output + ".tmp", args.output)
    print(f"options_doc: wrote {args.output} ({sum(len(r) for _, r in blocks)} options in {len(blocks)} tables)")


if __name__ == "__main__":
    main()
