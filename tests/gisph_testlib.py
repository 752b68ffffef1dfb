"""Helpers for the tests that run the granular_isph executable (paths come from ctest's environment)."""
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import h5py
import numpy as np

BINARY = os.environ.get("GRANULAR_ISPH", os.path.join(os.path.dirname(__file__), "..", "build", "granular_isph"))
MPIEXEC = os.environ.get("MPIEXEC", "mpirun")
INPUT_DIR = os.environ.get("INPUT_DIR", os.path.join(os.path.dirname(__file__), "..", "input"))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
from gisph_env import mpi_env  # noqa: E402  (the environment of tools/mpi_env.sh)

ENV = mpi_env()
# The default rtol of both solves in a Newtonian scene (kNewtonianViscousRtol and kPressureRtol,
# include/granular_isph/linear_system.hpp): the tests that compare two runs "to solver tolerance" allow
# 100 times it.
NEWTONIAN_RTOL = 1e-6


def run(options, ranks=1, check=True, timeout=600):
    """Runs the binary on `ranks` ranks (ranks=0: a singleton without mpirun)."""
    cmd = ([BINARY] if ranks == 0 else [MPIEXEC, "-n", str(ranks), "--oversubscribe", BINARY]) + list(options)
    proc = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


# The runs' directories of this test: removed by report() when every check passed (a 3D dam break
# writes 260 MB; repeated ctest runs filled a disk), kept when one failed or GISPH_KEEP_SCRATCH=1.
_scratch_dirs = []


def scratch(prefix):
    path = tempfile.mkdtemp(prefix=f"gisph_{prefix}_")
    _scratch_dirs.append(path)
    return path


def steps(output_dir):
    with h5py.File(os.path.join(output_dir, "fields.h5"), "r") as f:
        return sorted(f["steps"].keys())


def steps_csv(output_dir):
    """The rows of OUTPUT_DIR/steps.csv as dicts of strings (docs/output.md)."""
    import csv
    with open(os.path.join(output_dir, "steps.csv")) as f:
        return list(csv.DictReader(f))


def steps_columns(output_dir):
    """The columns of OUTPUT_DIR/steps.csv as float arrays, by column name."""
    rows = steps_csv(output_dir)
    return {name: np.array([float(r[name]) for r in rows]) for name in (rows[0].keys() if rows else [])}


def read_step(output_dir, step=None):
    """All datasets and attributes of one step (default: the last), rows sorted by particle id."""
    with h5py.File(os.path.join(output_dir, "fields.h5"), "r") as f:
        name = step if step is not None else sorted(f["steps"].keys())[-1]
        g = f["steps"][name]
        order = np.argsort(g["id"][...])
        data = {k: g[k][...][order] for k in g.keys()}
        data["attrs"] = dict(g.attrs)
    return data


def xdmf_items(output_dir):
    """(path inside HDF5 file, dims) for every DataItem of fields.xmf."""
    root = ET.parse(os.path.join(output_dir, "fields.xmf")).getroot()
    items = []
    for item in root.iter("DataItem"):
        dims = tuple(int(v) for v in item.attrib["Dimensions"].split())
        file_name, path = item.text.strip().split(":", 1)
        items.append((file_name, path, dims, item.attrib["NumberType"], int(item.attrib["Precision"])))
    return items


def report(results):
    """Prints the closing line ctest users and CI read, and returns the exit code."""
    failed = [name for name, ok in results if not ok]
    for name, ok in results:
        print(("PASS " if ok else "FAIL ") + name)
    print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    if failed or os.environ.get("GISPH_KEEP_SCRATCH") == "1":
        for path in _scratch_dirs:
            print(f"kept run directory {path}")
    else:
        for path in _scratch_dirs:
            shutil.rmtree(path, ignore_errors=True)
    return 1 if failed else 0
