#!/usr/bin/python3
"""Benchmark of the fully implicit ISPH step (Newtonian): time per step, its breakdown, and the step
time in units of one MatMult with the step's matrices ("MatMult-equivalents").

Case: input/hydrostatic_3d.opts (water at rest in a 3D tank, dx = 1 cm), scaled with command-line
overrides to a W x W x H block of fluid in a tank of 3 wall layers open at the top (Hw = H + 0.08):
    -wall_box_0 0,0,0,W,W,Hw -fluid_box_0 0,0,0,W,W,H -domain_hi W+0.03,W+0.03,Hw+0.02
Optionally with -fluid_box_0_velocity 0.1,0,0 (the fluid sloshes: case "slosh"; at rest: case "rest").
Case "dambreak": input/dam_break_3d.opts (a water column collapsing in a 3D box, the case the issue names)
scaled by DAM_BREAK_SCALE.

Every run uses -max_steps STEPS -output_interval 100 (only step 0 written) and
-log_view :log.csv:ascii_csv; the script reads, per rank, the time of every log stage and of the PETSc
events inside the Motion stage (KSPSolve, PCSetUp, PCApply, MatMult, MatAssemblyBegin/End), and the
iteration counts visc_its / ppe_its from OUTPUT_DIR/steps.csv.

Definitions (see docs/performance.md):
  * a stage or event time is the maximum over ranks of its total in the run;
  * step time = max over ranks of sum over the loop stages (Migrate, Halo, Neighbours, State, Motion,
    Output) of (stage time / calls), Motion and Migrate called STEPS times, the others STEPS + 1;
  * solver = PCSetUp + KSPSolve inside Motion (PETSc 3.18 logs KSPSolve after KSPSetUp, so the two are
    disjoint; PCApply and MatMult are inside KSPSolve); own assembly = Motion - solver;
  * t_matmult (both systems) = Motion MatMult time / Motion MatMult count (both systems' MatMults);
  * PPE-only MatMult: --ppe-matmult adds one run per size (largest rank count) with the viscous solve
    reduced to one Richardson/Jacobi sweep per component (PPE_MATMULT_OPTS): its MatMults are then
    (ppe_its + 1) of the PPE matrix and 3 of the viscous matrix per step, which with the default run's
    counts separates the two matrices (same rows: both systems have one row per fluid particle);
  * ratio = step time / t_matmult;
  * steady step = median of steps.csv's wall_seconds over the steps after the first WARMUP_STEPS (3): those
    also pay the first touch of the process's memory (page faults), once in a run of any length;
    steady ratio = steady step / t_matmult.

Usage:
  /usr/bin/python3 tools/bench_isph.py scaling [--sizes 50k,200k,400k] [--ranks 1,2] [--repeats 3]
  /usr/bin/python3 tools/bench_isph.py amg [--amg-size 200k] [--ranks 2] [--repeats 1] [--amg-case slosh]
  /usr/bin/python3 tools/bench_isph.py opts --set 'LABEL=-opt value ...' [--set ...] [--sizes 50k]
      [--ranks 2] [--repeats 3] [--cases slosh]   (option sets given on the command line; the repeats
      are interleaved, round by round, so that a slow spell on the shared machine hits every set)
  /usr/bin/python3 tools/bench_isph.py report   (tables, medians CSVs and PNG from isph_runs.csv)
Writes docs/bench/isph_runs.csv (every run, appended), docs/bench/isph_scaling.csv,
docs/bench/isph_amg.csv (medians) and docs/bench/isph_scaling.png; opts: docs/bench/isph_opts.csv (medians).
"""

from gisph_env import mpi_env
import argparse
import csv
import hashlib
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LOOP_STAGES = ["Migrate", "Halo", "Neighbours", "State", "Motion", "Output"]
EVENTS = ["KSPSolve", "PCSetUp", "PCApply", "MatMult", "MatAssemblyBegin", "MatAssemblyEnd"]
# our own events (src/linear_system.cpp, src/logging.cpp, src/block_ssor_cg.cpp), absent from logs of
# older binaries: 0 then. Per run, so that a change to one pass is read by that pass's own time.
OWN_EVENTS = ["RowsToMatrix", "NearestPairMat", "PpeRows", "ViscRows", "BlockSsorApply"]
# steps left out of the steady step time (steps.csv wall_seconds): they include first-touch page faults
WARMUP_STEPS = 3
# the block Jacobi-CG of the viscous components (src/block_cg.cpp): counted as solver time (KSPSolve_s
# includes it), and its products (BlockMatMult, logged inside MatMult) are left out of t_matmult
BLOCK_EVENTS = ["BlockJacobiCG", "BlockSsorCG", "BlockMatMult"]
# fluid block W x W x H [m]; the tank is 3 wall layers around it, 8 cm higher than the fluid
SIZES = {"50k": (0.40, 0.20), "200k": (0.68, 0.34), "400k": (0.86, 0.43)}
# case "dambreak" (issue 3's "3D dam-break boxes"): input/dam_break_3d.opts (a column a x a x 2a,
# a = 0.2 m, against the end of a tank 4a x a x 2.5a, water, dx 1 cm) with its lengths multiplied by
# this factor; particles in all (fluid + 3 wall layers on five faces) 54k, 203k, 398k, of them fluid
# 16k, 86k, 195k: the tank is mostly empty before the collapse, as a dam break's is
DAM_BREAK_SCALE = {"50k": 1.0, "200k": 1.75, "400k": 2.3}

AMG_SETS = [
    ("default", []),
    ("ppe HMIS+ext+i+Pmax4", ["-ppe_pc_hypre_boomeramg_coarsen_type", "HMIS",
                              "-ppe_pc_hypre_boomeramg_interp_type", "ext+i", "-ppe_pc_hypre_boomeramg_P_max", "4"]),
    ("ppe HMIS+ext+i+Pmax4+agg_nl1", ["-ppe_pc_hypre_boomeramg_coarsen_type", "HMIS",
                                      "-ppe_pc_hypre_boomeramg_interp_type", "ext+i",
                                      "-ppe_pc_hypre_boomeramg_P_max", "4", "-ppe_pc_hypre_boomeramg_agg_nl", "1"]),
    ("ppe strong_threshold 0.5", ["-ppe_pc_hypre_boomeramg_strong_threshold", "0.5"]),
    ("visc HMIS+ext+i+Pmax4", ["-visc_pc_hypre_boomeramg_coarsen_type", "HMIS",
                               "-visc_pc_hypre_boomeramg_interp_type", "ext+i", "-visc_pc_hypre_boomeramg_P_max", "4"]),
    ("visc HMIS+ext+i+Pmax4+agg_nl1", ["-visc_pc_hypre_boomeramg_coarsen_type", "HMIS",
                                       "-visc_pc_hypre_boomeramg_interp_type", "ext+i",
                                       "-visc_pc_hypre_boomeramg_P_max", "4", "-visc_pc_hypre_boomeramg_agg_nl", "1"]),
    ("visc strong_threshold 0.5", ["-visc_pc_hypre_boomeramg_strong_threshold", "0.5"]),
    ("ppe cg", ["-ppe_ksp_type", "cg"]),
    # beyond the brief's list: both systems with the aggressive set, and the viscous system without AMG
    ("both HMIS+ext+i+Pmax4+agg_nl1", ["-ppe_pc_hypre_boomeramg_coarsen_type", "HMIS",
                                       "-ppe_pc_hypre_boomeramg_interp_type", "ext+i",
                                       "-ppe_pc_hypre_boomeramg_P_max", "4", "-ppe_pc_hypre_boomeramg_agg_nl", "1",
                                       "-visc_pc_hypre_boomeramg_coarsen_type", "HMIS",
                                       "-visc_pc_hypre_boomeramg_interp_type", "ext+i",
                                       "-visc_pc_hypre_boomeramg_P_max", "4", "-visc_pc_hypre_boomeramg_agg_nl", "1"]),
    ("visc jacobi", ["-visc_pc_type", "jacobi"]),
    ("visc jacobi + ppe HMIS+ext+i+Pmax4+agg_nl1", ["-visc_pc_type", "jacobi",
                                                    "-ppe_pc_hypre_boomeramg_coarsen_type", "HMIS",
                                                    "-ppe_pc_hypre_boomeramg_interp_type", "ext+i",
                                                    "-ppe_pc_hypre_boomeramg_P_max", "4",
                                                    "-ppe_pc_hypre_boomeramg_agg_nl", "1"]),
]
# (preonly is refused with the nonzero initial guess: one Richardson/Jacobi sweep per component instead,
# i.e. exactly 1 MatMult of the viscous matrix per component solve; every other MatMult is the PPE's)
PPE_MATMULT_OPTS = ["-visc_ksp_type", "richardson", "-visc_ksp_max_it", "1", "-visc_ksp_convergence_test", "skip",
                    "-visc_ksp_norm_type", "none", "-visc_pc_type", "jacobi"]




def case_options(size, case, steps):
    if case == "dambreak":
        return dam_break_options(size, steps)
    w, h = SIZES[size]
    hw = h + 0.08
    f = lambda *v: ",".join(f"{x:.6g}" for x in v)
    o = ["-options_file", "input/hydrostatic_3d.opts",
         "-wall_box_0", f(0, 0, 0, w, w, hw), "-fluid_box_0", f(0, 0, 0, w, w, h),
         "-domain_hi", f(w + 0.03, w + 0.03, hw + 0.02),
         "-max_steps", str(steps), "-output_interval", "100", "-log_interval", "100000"]
    if case == "slosh":
        o += ["-fluid_box_0_velocity", "0.1,0,0"]
    return o


def dam_break_options(size, steps):
    """input/dam_break_3d.opts with every length but dx multiplied by DAM_BREAK_SCALE[size]."""
    k = DAM_BREAK_SCALE[size]
    f = lambda *v: ",".join(f"{x:.6g}" for x in v)
    return ["-options_file", "input/dam_break_3d.opts",
            "-wall_box_0", f(0, 0, 0, 0.8 * k, 0.2 * k, 0.5 * k), "-fluid_box_0", f(0, 0, 0, 0.2 * k, 0.2 * k, 0.4 * k),
            "-domain_hi", f(0.8 * k + 0.04, 0.2 * k + 0.04, 0.5 * k + 0.1),
            "-max_steps", str(steps), "-output_interval", "100", "-log_interval", "100000"]


def parse_log(path):
    """{(stage, event): {rank: (count, seconds)}} from PETSc's ascii_csv log."""
    t = {}
    with open(path) as f:
        for row in csv.reader(f):
            if len(row) >= 5 and row[2].isdigit():
                t.setdefault((row[0], row[1]), {})[int(row[2])] = (float(row[3]), float(row[4]))
    return t


def busy_seconds():
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return (sum(v[:8]) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")


def run_one(binary, env, size, ranks, steps, case, label, extra, keep=False):
    work = tempfile.mkdtemp(prefix=f"gisph_isph_{size}_{ranks}_")
    out_dir, log_csv = os.path.join(work, "out"), os.path.join(work, "log.csv")
    cmd = (["mpirun", "-n", str(ranks), binary] + case_options(size, case, steps) + extra
           + ["-output_dir", out_dir, "-log_view", f":{log_csv}:ascii_csv"])
    shown = " ".join(["mpirun", "-n", str(ranks), "build/granular_isph"] + cmd[4:]).replace(work, "<tmp>")
    t0, b0 = time.perf_counter(), busy_seconds()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    busy = (busy_seconds() - b0) / wall  # cores busy on the whole machine (ours included)
    text = proc.stdout + proc.stderr
    row = {"size": size, "case": case, "label": label, "ranks": ranks, "steps": steps, "wall_s": wall,
           "machine_busy_cores": busy, "command": shown, "ok": 0}
    try:
        if proc.returncode != 0:
            err = [l for l in text.splitlines() if "rror" in l or "failed" in l]
            row["error"] = (err[0] if err else text.strip().splitlines()[-1])[:300]
            return row
        m = re.search(r"particles (\d+) \(fluid (\d+), wall (\d+)", text)
        row.update(particles=int(m.group(1)), fluid=int(m.group(2)), wall=int(m.group(3)))
        ev = parse_log(log_csv)
        mx = lambda st, e: max(v[1] for v in ev[(st, e)].values())
        calls = {s: (steps if s in ("Motion", "Migrate") else steps + 1) for s in LOOP_STAGES}
        row["step_s"] = max(sum(ev[(s, "summary")][r][1] / calls[s] for s in LOOP_STAGES) for r in range(ranks))
        for s in LOOP_STAGES + ["Set-up", "Main Stage"]:
            row[f"{s.lower().replace(' ', '_').replace('-', '')}_s"] = mx(s, "summary") / (calls.get(s, 1))
        for e in EVENTS:
            row[f"{e}_s"] = mx("Motion", e) / steps
            row[f"{e}_count"] = ev[("Motion", e)][0][0] / steps
        for e in OWN_EVENTS:
            row[f"{e}_s"] = mx("Motion", e) / steps if ("Motion", e) in ev else 0.0
        for e in BLOCK_EVENTS:
            if ("Motion", e) not in ev:
                ev[("Motion", e)] = {r: (0.0, 0.0) for r in range(ranks)}
        blk = lambda e, r: ev[("Motion", e)][r][1]
        row["BlockJacobiCG_s"] = mx("Motion", "BlockJacobiCG") / steps
        row["BlockSsorCG_s"] = mx("Motion", "BlockSsorCG") / steps
        blk_solve = lambda r: blk("BlockJacobiCG", r) + blk("BlockSsorCG", r)  # one of them runs
        row["KSPSolve_s"] = max(ev[("Motion", "KSPSolve")][r][1] + blk_solve(r)
                                for r in range(ranks)) / steps
        row["solver_s"] = max(ev[("Motion", "KSPSolve")][r][1] + blk_solve(r)
                              + ev[("Motion", "PCSetUp")][r][1] for r in range(ranks)) / steps
        row["own_assembly_s"] = max(ev[("Motion", "summary")][r][1] - ev[("Motion", "KSPSolve")][r][1]
                                    - blk_solve(r) - ev[("Motion", "PCSetUp")][r][1]
                                    for r in range(ranks)) / steps
        mm_c = ev[("Motion", "MatMult")][0][0] - ev[("Motion", "BlockMatMult")][0][0]
        mm_t = max(ev[("Motion", "MatMult")][r][1] - blk("BlockMatMult", r) for r in range(ranks))
        row["t_matmult_s"] = mm_t / mm_c if mm_c else float("nan")
        # flops per MatMult, summed over ranks = 2 nnz (a check of which matrix it is)
        with open(log_csv) as f:
            rows = [r for r in csv.reader(f) if len(r) > 8 and r[0] == "Motion"]
        fl = [float(r[8]) for r in rows if r[1] == "MatMult"] + [-float(r[8]) for r in rows if r[1] == "BlockMatMult"]
        row["matmult_flops"] = sum(fl) / mm_c if mm_c else float("nan")
        row["ratio_step_over_matmult"] = row["step_s"] / row["t_matmult_s"]
        with open(os.path.join(out_dir, "steps.csv")) as f:
            st = list(csv.DictReader(f))
        row["visc_its"] = statistics.mean(int(r["visc_its"]) for r in st)
        row["ppe_its"] = statistics.mean(int(r["ppe_its"]) for r in st)
        row["its_per_step"] = " ".join(f"{r['visc_its']}/{r['ppe_its']}" for r in st)
        row["steps_csv_wall_s_after_first"] = statistics.mean(float(r["wall_seconds"]) for r in st[1:])
        row["steps_csv_wall_s_first"] = float(st[0]["wall_seconds"])
        # the steady step: the first steps also pay the kernel's zeroing of memory the process touches
        # for the first time (perf: clear_page_erms, about a second a step in steps 1-3 of the 400k tank),
        # once in a run of any length; the median of the later steps is what every further step costs
        later = [float(r["wall_seconds"]) for r in st[WARMUP_STEPS:]] or [float(st[-1]["wall_seconds"])]
        row["steady_step_s"] = statistics.median(later)
        row["ratio_steady_over_matmult"] = row["steady_step_s"] / row["t_matmult_s"]
        row["max_speed_end"] = float(st[-1]["max_speed"])
        row["ok"] = 1
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    return row


RUN_COLUMNS = ["part", "size", "case", "label", "ranks", "repeat", "ok", "error", "particles", "fluid", "wall",
               "steps", "step_s", "motion_s", "solver_s", "own_assembly_s", "PCSetUp_s", "KSPSolve_s", "PCApply_s",
               "MatMult_s", "MatMult_count", "MatAssemblyBegin_s", "MatAssemblyEnd_s", "RowsToMatrix_s", "NearestPairMat_s",
               "PpeRows_s", "ViscRows_s", "BlockSsorApply_s", "BlockJacobiCG_s", "BlockSsorCG_s",
               "KSPSolve_count",
               "PCSetUp_count", "t_matmult_s", "matmult_flops", "ratio_step_over_matmult", "steady_step_s",
               "ratio_steady_over_matmult", "visc_its", "ppe_its",
               "its_per_step", "migrate_s", "halo_s", "neighbours_s", "state_s", "output_s", "setup_s",
               "main_stage_s", "steps_csv_wall_s_first", "steps_csv_wall_s_after_first", "max_speed_end",
               "wall_s", "machine_busy_cores", "loadavg1_before", "binary_sha256", "command"]


def write_csv(path, rows, columns, append=False):
    exists = append and os.path.exists(path)
    if exists:  # a file with an older set of columns is rewritten with the new ones (missing: empty)
        with open(path, newline="") as f:
            old = list(csv.DictReader(f))
            header = old[0].keys() if old else columns
        if list(header) != list(columns):
            with open(path, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
                w.writeheader()
                w.writerows(old)
    with open(path, "a" if append else "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        if not exists:
            w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


MED = ["step_s", "motion_s", "solver_s", "own_assembly_s", "PCSetUp_s", "KSPSolve_s", "PCApply_s", "MatMult_s",
       "MatMult_count", "MatAssemblyBegin_s", "MatAssemblyEnd_s", "RowsToMatrix_s", "NearestPairMat_s", "t_matmult_s",
       "ratio_step_over_matmult", "steady_step_s", "ratio_steady_over_matmult",
       "visc_its", "ppe_its", "migrate_s", "halo_s", "neighbours_s", "state_s", "output_s", "setup_s",
       "main_stage_s", "wall_s", "machine_busy_cores"]


def medians(rows, keys):
    out = []
    groups = {}
    for r in rows:
        if r["ok"]:
            groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    for k, g in groups.items():
        m = dict(zip(keys, k))
        m.update(particles=g[0]["particles"], fluid=g[0]["fluid"], wall=g[0]["wall"], repeats=len(g),
                 its_per_step=g[0]["its_per_step"])
        for c in MED:
            m[c] = statistics.median(r[c] for r in g)
        m["machine_busy_cores_max"] = max(r["machine_busy_cores"] for r in g)
        out.append(m)
    return out


def opts_table(med):
    """Markdown table of option-set medians; the breakdown also in MatMult-equivalents (/ t_matmult)."""
    lines = ["| size | case | ranks | options | runs | step [s] | MatMult [ms] | step / MatMult | steady step [s] "
             "| steady / MatMult | PCSetUp | KSPSolve "
             "| own assembly (of it: rows to matrix, nearest-pair matrix) | neighbours | rest | its visc/ppe |",
             "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for m in med:
        t = m["t_matmult_s"]
        rest = m["step_s"] - m["motion_s"] - m["neighbours_s"]
        eq = lambda v: f"{v / t:.0f}"
        lines.append(
            f"| {m['size']} | {m['case']} | {m['ranks']} | {m['label']} | {m['repeats']} | {m['step_s']:.3g} "
            f"| {t * 1e3:.3g} | **{m['ratio_step_over_matmult']:.0f}** | {m['steady_step_s']:.3g} "
            f"| **{m['ratio_steady_over_matmult']:.0f}** | {eq(m['PCSetUp_s'])} | {eq(m['KSPSolve_s'])} "
            f"| {eq(m['own_assembly_s'])} ({eq(m['RowsToMatrix_s'])}, {eq(m['NearestPairMat_s'])}) "
            f"| {eq(m['neighbours_s'])} | {eq(rest)} | {m['visc_its']:.3g}/{m['ppe_its']:.3g} |")
    return "\n".join(lines)


def load_runs(path):
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            for k, v in r.items():
                if k not in ("part", "size", "case", "label", "its_per_step", "command", "error", "binary_sha256"):
                    try:
                        r[k] = float(v) if v not in ("", None) else None
                    except ValueError:
                        pass
            r["ranks"], r["ok"] = int(r["ranks"]), int(r["ok"])
            for e in OWN_EVENTS:  # runs from before these events existed
                if r.get(f"{e}_s") is None:
                    r[f"{e}_s"] = 0.0
            for k in ("steady_step_s", "ratio_steady_over_matmult"):  # older runs: no steady step (nan)
                if r.get(k) is None:
                    r[k] = float("nan")
            rows.append(r)
    return rows


def report(out):
    """Markdown tables (for docs/performance.md) from isph_runs.csv, the medians CSVs and the plot."""
    runs = load_runs(os.path.join(out, "isph_runs.csv"))
    ms = lambda v: f"{v * 1e3:.3g}"
    sc = [r for r in runs if r["part"] == "scaling"]
    med = medians(sc, ["size", "case", "label", "ranks"])
    for m in med:  # flops per MatMult, a deterministic check of which matrix a MatMult is
        g = [r for r in sc if r["ok"] and (r["size"], r["case"], r["label"], r["ranks"]) ==
             (m["size"], m["case"], m["label"], m["ranks"])]
        m["matmult_flops"] = statistics.median(r["matmult_flops"] for r in g)
        # MatMults per step the iteration counts predict: CG (visc) its + 1 per component, GMRES (ppe) its + 1
        m["matmult_unexplained"] = m["MatMult_count"] - (m["visc_its"] + 3) - (m["ppe_its"] + 1) \
            if m["label"] == "default" else m["MatMult_count"] - 3 - (m["ppe_its"] + 1)
    # PPE matrix alone: flops per call from the two runs (default and one-sweep viscous), time per call at
    # the default run's average rate (time per flop)
    for m in med:
        m["t_matmult_ppe_s"] = None
        r1 = next((x for x in med if x["label"] == "ppe_matmult" and x["size"] == m["size"]), None)
        d = next((x for x in med if x["label"] == "default" and x["case"] == "rest" and x["size"] == m["size"]
                  and x["ranks"] == (r1["ranks"] if r1 else 0)), None)
        if r1 and d:
            v_d, p_d = d["visc_its"] + 3, d["ppe_its"] + 1
            v_r, p_r = 3, r1["ppe_its"] + 1
            Fd, Fr = d["matmult_flops"] * d["MatMult_count"], r1["matmult_flops"] * r1["MatMult_count"]
            det = v_d * p_r - v_r * p_d
            F_v, F_p = (Fd * p_r - Fr * p_d) / det, (v_d * Fr - v_r * Fd) / det
            m["flops_visc"], m["flops_ppe"] = F_v, F_p
            m["t_matmult_ppe_s"] = m["t_matmult_s"] * F_p / m["matmult_flops"] if m["label"] == "default" else None
            m["ratio_step_over_ppe_matmult"] = m["step_s"] / m["t_matmult_ppe_s"] if m["t_matmult_ppe_s"] else None
    cols = ["size", "case", "label", "ranks", "particles", "fluid", "wall", "repeats"] + MED + \
        ["matmult_flops", "matmult_unexplained", "flops_visc", "flops_ppe", "t_matmult_ppe_s",
         "ratio_step_over_ppe_matmult", "machine_busy_cores_max", "its_per_step"]
    order = {"50k": 0, "200k": 1, "400k": 2}
    med.sort(key=lambda m: (m["label"] != "default", m["case"] != "rest", order.get(m["size"], 9), m["ranks"]))
    write_csv(os.path.join(out, "isph_scaling.csv"), med, cols)
    print("| case | particles (fluid) | ranks | runs | step [s] | PCSetUp | KSPSolve (PCApply, MatMult) "
          "| own assembly (MatAssembly) | neighbours | state + halo + migrate | output | its visc/ppe "
          "| MatMult [ms] | step / MatMult |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for m in med:
        if m["label"] != "default":
            continue
        print(f"| {m['case']} | {m['particles']:.0f} ({m['fluid']:.0f}) | {m['ranks']} | {m['repeats']} "
              f"| {m['step_s']:.3g} | {m['PCSetUp_s']:.3g} | {m['KSPSolve_s']:.3g} ({m['PCApply_s']:.3g}, "
              f"{m['MatMult_s']:.3g}) | {m['own_assembly_s']:.3g} ({m['MatAssemblyBegin_s'] + m['MatAssemblyEnd_s']:.2g}) "
              f"| {m['neighbours_s']:.3g} | {m['state_s'] + m['halo_s'] + m['migrate_s']:.3g} | {m['output_s']:.2g} "
              f"| {m['visc_its']:.3g}/{m['ppe_its']:.3g} | {ms(m['t_matmult_s'])} "
              f"| {m['ratio_step_over_matmult']:.0f} |")
    print("\nPPE matrix alone (flops separation):")
    print("| case | particles | ranks | flops/MatMult visc | flops/MatMult ppe | flops/MatMult avg (default run) "
          "| MatMult ppe [ms] | step / MatMult ppe | unexplained MatMults/step |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for m in med:
        if m["label"] == "default" and m.get("flops_ppe"):
            print(f"| {m['case']} | {m['particles']:.0f} | {m['ranks']} | {m['flops_visc']:.4g} | {m['flops_ppe']:.4g} "
                  f"| {m['matmult_flops']:.4g} | {ms(m['t_matmult_ppe_s'])} | {m['ratio_step_over_ppe_matmult']:.0f} "
                  f"| {m['matmult_unexplained']:.2g} |")
    am = [r for r in runs if r["part"] == "amg"]
    if am:
        amed = medians(am, ["size", "case", "label", "ranks"])
        labels = [l for l, _ in AMG_SETS]
        amed.sort(key=lambda m: (order.get(m["size"], 9), labels.index(m["label"]) if m["label"] in labels else 99))
        write_csv(os.path.join(out, "isph_amg.csv"), amed,
                  ["size", "case", "label", "ranks", "particles", "fluid", "wall", "repeats"] + MED
                  + ["machine_busy_cores_max", "its_per_step"])
        ref = {m["size"]: m["t_matmult_s"] for m in amed if m["label"] == "default"}
        print("\n| size | options | runs | step [s] | PCSetUp | KSPSolve | own assembly | its visc/ppe (per step) "
              "| MatMult [ms] | step / MatMult | step / default's MatMult |")
        print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for m in amed:
            print(f"| {m['particles']:.0f} | {m['label']} | {m['repeats']} | {m['step_s']:.3g} | {m['PCSetUp_s']:.3g} | {m['KSPSolve_s']:.3g} "
                  f"| {m['own_assembly_s']:.3g} | {m['visc_its']:.3g}/{m['ppe_its']:.3g} ({m['its_per_step']}) "
                  f"| {ms(m['t_matmult_s'])} | {m['ratio_step_over_matmult']:.0f} "
                  f"| {m['step_s'] / ref[m['size']]:.0f} |")
        for r in am:
            if not r["ok"]:
                print(f"FAILED {r['label']}: {r.get('error')}\n  {r['command']}")
    op = [r for r in runs if r["part"] == "opts"]
    if op:
        omed = medians(op, ["size", "case", "label", "ranks"])
        omed.sort(key=lambda m: (order.get(m["size"], 9), m["case"], m["ranks"], m["label"]))
        write_csv(os.path.join(out, "isph_opts.csv"), omed,
                  ["size", "case", "label", "ranks", "particles", "fluid", "wall", "repeats"] + MED
                  + ["machine_busy_cores_max", "its_per_step"])
        print("\n" + opts_table(omed))
    plot(med, os.path.join(out, "isph_scaling.png"))


def plot(med, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    parts = [("PCSetUp_s", "PCSetUp (BoomerAMG set-up)"), ("KSPSolve_s", "KSPSolve"),
             ("own_assembly_s", "own assembly (Motion - solver)"), ("neighbours_s", "Neighbours"),
             ("other_s", "State + Halo + Migrate + Output")]
    rows = [m for m in med if m["label"] == "default"]
    fig, ax = plt.subplots(figsize=(9, 5))
    x = range(len(rows))
    bottom = [0.0] * len(rows)
    for key, lab in parts:
        v = [(m["state_s"] + m["halo_s"] + m["migrate_s"] + m["output_s"]) if key == "other_s" else m[key]
             for m in rows]
        ax.bar(x, v, bottom=bottom, label=lab)
        bottom = [b + y for b, y in zip(bottom, v)]
    for i, m in enumerate(rows):
        ax.text(i, bottom[i], f"{m['ratio_step_over_matmult']:.0f}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(list(x))
    ax.set_xticklabels([f"{m['case']}\n{m['particles'] / 1e3:.0f}k\n{m['ranks']}r" for m in rows], fontsize=8)
    ax.set_ylabel("seconds per step (max over ranks), linear scale")
    ax.set_title("ISPH step breakdown (medians); number on top = step time / MatMult time", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("part", choices=["scaling", "amg", "opts", "report"])
    p.add_argument("--set", action="append", default=[], help="opts: LABEL=OPTIONS (repeatable)")
    p.add_argument("--sizes", default="50k,200k,400k")
    p.add_argument("--ranks", default=None, help="scaling: 1,2; amg: 2")
    p.add_argument("--repeats", type=int, default=None, help="scaling: 3; amg: 1")
    p.add_argument("--cases", default="rest,slosh", help="scaling: cases; slosh runs --slosh-repeats times")
    p.add_argument("--slosh-repeats", type=int, default=1)
    p.add_argument("--ppe-matmult", action="store_true",
                   help="scaling: one extra run per size/ranks with " + " ".join(PPE_MATMULT_OPTS))
    p.add_argument("--amg-case", default="slosh")
    p.add_argument("--amg-size", default="200k")
    p.add_argument("--amg-sets", default=None, help="comma-separated indices into the option sets")
    p.add_argument("--steps", type=int, default=4)
    p.add_argument("--warmup", type=int, default=1,
                   help="runs of the first planned case before the plan, not recorded: the first run of a command "
                        "read 0.1-0.3 s a step slower at 400k on 2 ranks (session 7)")
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "granular_isph"))
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "bench"))
    args = p.parse_args()
    if args.part == "report":
        report(args.out)
        return
    env = mpi_env()
    os.makedirs(args.out, exist_ok=True)
    bin_dir = tempfile.mkdtemp(prefix="gisph_isph_bin_")
    binary = os.path.join(bin_dir, "granular_isph")
    shutil.copy2(args.binary, binary)
    sha = hashlib.sha256(open(binary, "rb").read()).hexdigest()[:16]
    git = lambda *a: subprocess.run(["git", "-C", ROOT, *a], capture_output=True, text=True).stdout.strip()
    dirty = "dirty" if git("status", "--porcelain", "--", "src", "include") else "clean"
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    print(f"binary sha256 {sha}, git {git('rev-parse', '--short', 'HEAD')} src/include {dirty}; "
          f"{os.cpu_count()} cores, {cpu}; load {open('/proc/loadavg').read().split()[:3]}", flush=True)
    runs_path = os.path.join(args.out, "isph_runs.csv")
    t_start = time.perf_counter()
    plan = []  # (size, ranks, case, label, extra, repeat)
    binaries = {}  # label -> binary, where not the default one
    shas = {}
    if args.part == "scaling":
        ranks = [int(v) for v in (args.ranks or "1,2").split(",")]
        reps = args.repeats or 3
        sizes = args.sizes.split(",")
        for rep in range(reps):
            for s in sizes:
                for n in ranks:
                    for c in args.cases.split(","):
                        if c == "slosh" and rep >= args.slosh_repeats:
                            continue
                        plan.append((s, n, c, "default", [], rep))
        if args.ppe_matmult:
            for s in sizes:
                plan.append((s, max(ranks), "rest", "ppe_matmult", PPE_MATMULT_OPTS, 0))
    elif args.part == "opts":
        ranks = [int(v) for v in (args.ranks or "2").split(",")]
        # LABEL=OPTIONS, or LABEL@BINARY=OPTIONS to run another build (e.g. an older commit) in the same
        # interleaved rounds
        sets = []
        for x in args.set:
            lab, opts = x.split("=", 1)
            lab, other = lab.split("@", 1) if "@" in lab else (lab, None)
            if other:
                dst = os.path.join(bin_dir, f"granular_isph_{len(sets)}")
                shutil.copy2(other, dst)
                print(f"set {lab}: binary {other}, sha256 "
                      f"{hashlib.sha256(open(dst, 'rb').read()).hexdigest()[:16]}", flush=True)
                binaries[lab] = dst
            sets.append((lab, opts.split()))
        for rep in range(args.repeats or 3):
            for s in args.sizes.split(","):
                for c in args.cases.split(","):
                    for n in ranks:
                        for label, extra in sets:
                            plan.append((s, n, c, label, extra, rep))
    else:
        ranks = [int(v) for v in (args.ranks or "2").split(",")]
        reps = args.repeats or 1
        sets = AMG_SETS if args.amg_sets is None else [AMG_SETS[int(i)] for i in args.amg_sets.split(",")]
        for rep in range(reps):
            for label, extra in sets:
                for n in ranks:
                    plan.append((args.amg_size, n, args.amg_case, label, extra, rep))
    rows = []
    for w in range(args.warmup if plan else 0):
        s, n, c, label, extra, _ = plan[0]
        print(f"[warm-up {w + 1}/{args.warmup}] {s} {c} {n} rank(s) {label} (not recorded)", flush=True)
        run_one(binaries.get(label, binary), env, s, n, args.steps, c, label, extra)
    for i, (s, n, c, label, extra, rep) in enumerate(plan):
        print(f"[{i + 1}/{len(plan)}] {s} {c} {n} rank(s) {label} rep {rep} ... ", end="", flush=True)
        load = float(open("/proc/loadavg").read().split()[0])
        r = run_one(binaries.get(label, binary), env, s, n, args.steps, c, label, extra)
        r.update(part=args.part, repeat=rep, loadavg1_before=load,
                 binary_sha256=shas.setdefault(label, hashlib.sha256(
                     open(binaries.get(label, binary), "rb").read()).hexdigest()[:16]))
        rows.append(r)
        write_csv(runs_path, [r], RUN_COLUMNS, append=True)
        if r["ok"]:
            print(f"{r['particles']} particles, step {r['step_s']:.3f} s, PCSetUp {r['PCSetUp_s']:.3f}, "
                  f"KSPSolve {r['KSPSolve_s']:.3f}, own {r['own_assembly_s']:.3f}, its {r['its_per_step']}, "
                  f"t_mm {r['t_matmult_s'] * 1e3:.3f} ms, ratio {r['ratio_step_over_matmult']:.0f}, steady step "
                  f"{r['steady_step_s']:.3f} s, ratio {r['ratio_steady_over_matmult']:.0f}, "
                  f"wall {r['wall_s']:.0f} s", flush=True)
        else:
            print(f"FAILED: {r.get('error')}\n  {r['command']}", flush=True)
    med = medians(rows, ["size", "case", "label", "ranks"])
    name = {"scaling": "isph_scaling.csv", "amg": "isph_amg.csv", "opts": "isph_opts.csv"}[args.part]
    write_csv(os.path.join(args.out, name), med,
              ["size", "case", "label", "ranks", "particles", "fluid", "wall", "repeats"] + MED
              + ["machine_busy_cores_max", "its_per_step"])
    if args.part == "opts":
        print(opts_table(med))
    print(f"wrote {name}; benchmark wall {time.perf_counter() - t_start:.0f} s", flush=True)
    shutil.rmtree(bin_dir, ignore_errors=True)


if __name__ == "__main__":
    main()
