#!/usr/bin/python3
"""Benchmark of the foundation machinery: neighbour search, halo exchange, migration and output.

Runs build/granular_isph on 3D fluid cubes of n^3 particles (default n = 37, 59, 93: 50653, 205379 and
804357 particles) with a prescribed rigid rotation (so that migration and the halo do real work every
step) on 1 and 2 MPI ranks, each configuration --repeats times, and reads the per-rank time of every
PETSc log stage from `-log_view :file:ascii_csv` and the peak resident memory from `-memory_view`.

Normalisation (see docs/performance.md):
  * a stage time is the maximum over ranks of that stage's total time in the run;
  * Motion and Migrate run once per step; Halo, Neighbours and State run once per step plus once in the
    set-up (Simulation::prepare), so they are divided by (steps + 1);
  * Output is divided by the number of HDF5 files written: the field outputs (steps/*.h5, counted on
    disk) plus the one end-of-run checkpoint that the Output stage also writes;
  * per-particle values divide by the global particle count (not per rank), so perfect 2-rank scaling
    halves them;
  * total_s_per_step = max over ranks of the sum over the six loop stages of (stage time / calls), with
    Output amortised over its steps + 1 calls at the chosen output interval;
  * memory_bytes_per_particle = sum over ranks of the peak resident set size / particles.
The value reported for each configuration is the median over the repeats, taken per column.

Usage:  /usr/bin/python3 tools/bench_foundation.py [--sizes 37,59,93] [--ranks 1,2] [--repeats 3]
Writes docs/bench/foundation.csv (medians), docs/bench/foundation_runs.csv (every run),
docs/bench/foundation_ratio.csv (2-rank / 1-rank ratios) and docs/bench/foundation.png.
"""

from gisph_env import mpi_env
import argparse
import csv
import hashlib
import math
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STAGES = ["Motion", "Migrate", "Halo", "Neighbours", "State", "Output"]
PER_STEP = {"Motion": "motion", "Migrate": "migrate", "Halo": "halo", "Neighbours": "neighbours",
            "State": "state"}
MEDIAN_COLUMNS = ["neighbours_s_per_particle_step", "halo_s_per_particle_step",
                  "migrate_s_per_particle_step", "state_s_per_particle_step", "motion_s_per_particle_step",
                  "output_s_per_particle_write", "total_s_per_step", "memory_bytes_per_particle",
                  "memory_bytes_total", "wall_s", "neighbours_max_over_min_rank",
                  "state_gather_wait_s_per_step"]




def machine_info():
    model = "unknown"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    mem_kb = 0
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal"):
                mem_kb = int(line.split()[1])
    return {"nproc": os.cpu_count(), "cpu": model, "mem_gib": mem_kb / 2**20}


def case_options(n, steps, dx, dt, output_every, corner_shift):
    """Options of an n^3 cube of side n*dx rotating about its vertical axis."""
    side = n * dx
    margin = 5 * dx  # the corners move by corner_shift*dx per step; 20 steps of 0.1 dx = 2 dx < 5 dx
    r_corner = side / math.sqrt(2.0)
    omega = corner_shift * dx / (dt * r_corner)  # corner displacement per step = corner_shift * dx
    c = side / 2
    fmt = lambda *v: ",".join(f"{x:.10g}" for x in v)
    return [
        "-dim", "3", "-dx", f"{dx:.10g}",
        "-domain_lo", fmt(-margin, -margin, -margin), "-domain_hi", fmt(side + margin, side + margin, side + margin),
        "-fluid_box_0", fmt(0, 0, 0, side, side, side),
        "-motion", "rotation", "-motion_center", fmt(c, c, 0), "-motion_omega", f"{omega:.10g}",
        "-dt", f"{dt:.10g}", "-t_end", f"{steps * dt:.10g}", "-max_steps", str(steps),
        "-output_interval", f"{output_every * dt:.10g}", "-log_interval", "100000",
    ]


def parse_stage_csv(path):
    """{(stage, event): {rank: seconds}} from PETSc's ascii_csv log; event 'summary' = the whole stage."""
    times = {}
    with open(path) as f:
        for row in csv.reader(f):
            if len(row) >= 5 and row[2].isdigit():
                times.setdefault((row[0], row[1]), {})[int(row[2])] = float(row[4])
    return times


def busy_seconds():
    """CPU seconds spent by the whole machine (all processes, all cores) since boot, from /proc/stat."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    busy = sum(v[:8]) - v[3] - v[4]  # user nice system idle iowait irq softirq steal: all but idle, iowait
    return busy / os.sysconf("SC_CLK_TCK")


def children_seconds():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


class BenchError(RuntimeError):
    pass


def run_one(binary, binary_sha, env, n, ranks, steps, args, repeat):
    expected = n ** 3
    work = tempfile.mkdtemp(prefix=f"gisph_bench_{n}_{ranks}_")
    out_dir = os.path.join(work, "out")
    log_csv = os.path.join(work, "log.csv")
    opts = case_options(n, steps, args.dx, args.dt, args.output_every, args.corner_shift)
    cmd = ["mpirun", "-n", str(ranks), binary] + opts + [
        "-output_dir", out_dir, "-log_view", f":{log_csv}:ascii_csv", "-memory_view"]
    t0, busy0, mine0 = time.perf_counter(), busy_seconds(), children_seconds()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    # cores kept busy by other processes of the shared machine during this run (0 = quiet)
    foreign = max(0.0, (busy_seconds() - busy0) - (children_seconds() - mine0)) / wall
    text = proc.stdout + proc.stderr
    try:
        if proc.returncode != 0:
            raise BenchError(f"exit code {proc.returncode}\n--- output (tail) ---\n{text[-3000:]}")
        m = re.search(r"particles (\d+) \(fluid (\d+).*?per rank: ([\d ]+); imbalance ([\d.]+)", text)
        if not m:
            raise BenchError("no 'particles ...' start-up line in the output")
        total = int(m.group(1))
        per_rank = [int(v) for v in m.group(3).split()]
        if total != expected or len(per_rank) != ranks:
            raise BenchError(f"particle count {total} on {len(per_rank)} ranks, expected {expected} on {ranks}")
        m_done = re.search(r"done: step (\d+)", text)
        if not m_done or int(m_done.group(1)) != steps:
            raise BenchError(f"run did not end at step {steps}: {m_done.group(0) if m_done else 'no done line'}")
        m_end = re.findall(r"\bN (\d+) +imbalance ([\d.]+)", text)
        final_n, final_imbalance = (int(m_end[-1][0]), float(m_end[-1][1])) if m_end else (None, None)
        if final_n is not None and final_n != expected:
            raise BenchError(f"particle count changed during the run: {expected} -> {final_n}")
        lost = sum(int(v) for v in re.findall(r"(\d+) particle\(s\) left the domain", text))
        repartitions = len(re.findall(r"repartition at step", text))
        m_mem = re.search(r"Maximum \(over computational time\) process memory:\s+total\s+(\S+)", text)
        if not m_mem:
            raise BenchError("no -memory_view 'Maximum (over computational time)' line")
        mem_total = float(m_mem.group(1))
        events = parse_stage_csv(log_csv)
        stage_times = {stage: t for (stage, event), t in events.items() if event == "summary"}
        missing = [s for s in STAGES if s not in stage_times or len(stage_times[s]) != ranks]
        if missing:
            raise BenchError(f"stage(s) {missing} missing from {log_csv}")
        field_writes = len([f for f in os.listdir(os.path.join(out_dir, "steps")) if f.endswith(".h5")])
        expected_writes = len(set(range(0, steps + 1, args.output_every)) | {steps})
        if field_writes != expected_writes:
            raise BenchError(f"{field_writes} step files written, expected {expected_writes}")
        checkpoints = 1 if os.path.exists(os.path.join(out_dir, "checkpoint.h5")) else 0
        if checkpoints != 1:
            raise BenchError("no checkpoint.h5 at the end of the run")
        step_file_bytes = os.path.getsize(os.path.join(out_dir, "steps", f"{steps:06d}.h5"))
        checkpoint_bytes = os.path.getsize(os.path.join(out_dir, "checkpoint.h5"))
    except BenchError as e:
        raise BenchError(f"{e}\ncommand: {' '.join(cmd)}") from None
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    calls = {"Motion": steps, "Migrate": steps, "Halo": steps + 1, "Neighbours": steps + 1,
             "State": steps + 1, "Output": steps + 1}
    writes = field_writes + checkpoints
    row = {"particles": expected, "ranks": ranks, "repeat": repeat, "steps": steps,
           "field_writes": field_writes, "checkpoint_writes": checkpoints, "binary_sha256": binary_sha}
    for s in STAGES:
        row[f"{s.lower()}_s_max"] = max(stage_times[s].values())
    for s, key in PER_STEP.items():
        row[f"{key}_s_per_particle_step"] = row[f"{s.lower()}_s_max"] / (expected * calls[s])
    row["output_s_per_particle_write"] = row["output_s_max"] / (expected * writes)
    row["total_s_per_step"] = max(sum(stage_times[s][r] / calls[s] for s in STAGES) for r in range(ranks))
    row["setup_s_max"] = max(stage_times["Set-up"].values())
    # load imbalance: the ranks meet in State's density gather (SFBcastEnd), where the faster rank waits
    nb = stage_times["Neighbours"]
    row["neighbours_max_over_min_rank"] = max(nb.values()) / max(min(nb.values()), 1e-300)
    row["state_gather_wait_s_per_step"] = max(events.get(("State", "SFBcastEnd"), {0: 0.0}).values()) / calls["State"]
    row["memory_bytes_total"] = mem_total
    row["memory_bytes_per_particle"] = mem_total / expected
    row["wall_s"] = wall
    row["step_file_bytes"] = step_file_bytes
    row["checkpoint_bytes"] = checkpoint_bytes
    row["foreign_cpu_cores"] = foreign
    row["owned_per_rank_start"] = " ".join(map(str, per_rank))
    row["imbalance_end"] = final_imbalance
    row["repartitions"] = repartitions
    row["lost_particles"] = lost
    return row


def write_csv(path, rows, columns):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def plot(medians, path, info):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    series = [("neighbours_s_per_particle_step", "Neighbours", "C0"),
              ("state_s_per_particle_step", "State (density + halo gather)", "C1"),
              ("halo_s_per_particle_step", "Halo (ghost build)", "C2"),
              ("migrate_s_per_particle_step", "Migrate", "C3"),
              ("motion_s_per_particle_step", "Motion", "C4"),
              ("output_s_per_particle_write", "Output (per file written)", "C5")]
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for ranks, style, marker in [(1, "-", "o"), (2, "--", "s")]:
        rows = sorted((r for r in medians if r["ranks"] == ranks), key=lambda r: r["particles"])
        if not rows:
            continue
        x = [r["particles"] for r in rows]
        for key, label, color in series:
            ax.plot(x, [r[key] for r in rows], style, marker=marker, color=color,
                    label=f"{label}, {ranks} rank{'s' if ranks > 1 else ''}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles")
    ax.set_ylabel("seconds per particle per step (Output: per particle per file)")
    ax.set_title(f"granular_isph foundation stages, 3D, median of repeats\n{info['cpu']}, {info['nproc']} cores",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def fmt_us(v):
    return f"{v * 1e6:.3g}"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", default="37,59,93",
                   help="particles per cube edge, comma separated; particles = n^3 (default 37,59,93)")
    p.add_argument("--ranks", default="1,2", help="MPI rank counts (default 1,2)")
    p.add_argument("--repeats", type=int, default=3, help="runs per configuration; the median is reported")
    p.add_argument("--steps", default="auto",
                   help="steps per run: an integer, or 'auto' = clamp(round(5e6 / particles), 6, 20)")
    p.add_argument("--output-every", type=int, default=2, help="steps between field outputs (default 2)")
    p.add_argument("--dx", type=float, default=0.01, help="lattice spacing [m]")
    p.add_argument("--dt", type=float, default=0.001, help="time step [s]")
    p.add_argument("--corner-shift", type=float, default=0.1,
                   help="displacement of the cube's corners per step, in dx (sets -motion_omega)")
    p.add_argument("--binary", default=os.path.join(ROOT, "build", "granular_isph"))
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "bench"), help="directory of the CSV and PNG")
    p.add_argument("--keep", action="store_true", help="keep the temporary output directories")
    args = p.parse_args()
    sizes = [int(v) for v in args.sizes.split(",")]
    rank_counts = [int(v) for v in args.ranks.split(",")]

    def steps_for(n):
        if args.steps != "auto":
            return int(args.steps)
        return max(6, min(20, round(5e6 / n ** 3)))

    env = mpi_env()
    info = machine_info()
    os.makedirs(args.out, exist_ok=True)
    # Run a private copy of the binary: a rebuild of build/ during the benchmark cannot change it mid-way.
    bin_dir = tempfile.mkdtemp(prefix="gisph_bench_bin_")
    binary = os.path.join(bin_dir, "granular_isph")
    shutil.copy2(args.binary, binary)
    with open(binary, "rb") as f:
        sha = hashlib.sha256(f.read()).hexdigest()[:16]
    git = lambda *a: subprocess.run(["git", "-C", ROOT, *a], capture_output=True, text=True).stdout.strip()
    dirty = "dirty" if git("status", "--porcelain", "--", "src", "include", "CMakeLists.txt") else "clean"
    print(f"binary {args.binary} (mtime {time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(os.path.getmtime(args.binary)))}, "
          f"sha256 {sha}), git {git('rev-parse', '--short', 'HEAD')} with src/include {dirty}", flush=True)
    print(f"machine: {info['nproc']} cores, {info['cpu']}, {info['mem_gib']:.1f} GiB; "
          f"load average at start {open('/proc/loadavg').read().split()[:3]}", flush=True)
    t_start = time.perf_counter()
    runs = []
    raw_columns = (["particles", "ranks", "repeat", "steps", "field_writes", "checkpoint_writes"]
                   + [f"{s.lower()}_s_max" for s in STAGES] + ["setup_s_max"] + MEDIAN_COLUMNS
                   + ["owned_per_rank_start", "imbalance_end", "repartitions", "lost_particles",
                      "loadavg1_before", "foreign_cpu_cores", "step_file_bytes", "checkpoint_bytes",
                      "binary_sha256"])
    # repeats outermost, so that slow drifts of the shared machine hit every configuration alike
    for rep in range(args.repeats):
        for n in sizes:
            for ranks in rank_counts:
                steps = steps_for(n)
                print(f"repeat {rep + 1}/{args.repeats}: {n ** 3} particles, {ranks} rank(s), {steps} steps ... ",
                      end="", flush=True)
                load = float(open("/proc/loadavg").read().split()[0])
                try:
                    row = run_one(binary, sha, env, n, ranks, steps, args, rep)
                except BenchError as e:
                    print("FAILED")
                    write_csv(os.path.join(args.out, "foundation_runs.csv"), runs, raw_columns)
                    sys.exit(f"benchmark run failed: {e}")
                row["loadavg1_before"] = load
                runs.append(row)
                print(f"{row['wall_s']:.1f} s wall, neighbours {fmt_us(row['neighbours_s_per_particle_step'])} "
                      f"us/particle/step, other processes used {row['foreign_cpu_cores']:.2f} cores", flush=True)
                write_csv(os.path.join(args.out, "foundation_runs.csv"), runs, raw_columns)
    bench_wall = time.perf_counter() - t_start
    shutil.rmtree(bin_dir, ignore_errors=True)

    medians = []
    for n in sizes:
        for ranks in rank_counts:
            group = [r for r in runs if r["particles"] == n ** 3 and r["ranks"] == ranks]
            m = {"particles": n ** 3, "ranks": ranks, "steps": group[0]["steps"],
                 "field_writes": group[0]["field_writes"], "repeats": len(group)}
            for c in MEDIAN_COLUMNS:
                m[c] = statistics.median(r[c] for r in group)
            m["foreign_cpu_cores_max"] = max(r["foreign_cpu_cores"] for r in group)
            m["step_file_bytes"] = group[0]["step_file_bytes"]
            m["checkpoint_bytes"] = group[0]["checkpoint_bytes"]
            m["repartitions"] = sum(r["repartitions"] for r in group)
            m["lost_particles"] = sum(r["lost_particles"] for r in group)
            medians.append(m)
    write_csv(os.path.join(args.out, "foundation.csv"), medians,
              ["particles", "ranks", "steps", "field_writes", "repeats"] + MEDIAN_COLUMNS
              + ["foreign_cpu_cores_max", "step_file_bytes", "checkpoint_bytes", "repartitions",
                 "lost_particles"])

    ratio_keys = [c for c in MEDIAN_COLUMNS if c not in ("memory_bytes_total", "neighbours_max_over_min_rank",
                                                      "state_gather_wait_s_per_step")]
    ratios = []
    if 1 in rank_counts:
        for n in sizes:
            one = next(m for m in medians if m["particles"] == n ** 3 and m["ranks"] == 1)
            for m in medians:
                if m["particles"] == n ** 3 and m["ranks"] != 1:
                    ratios.append({"particles": n ** 3, "ranks": m["ranks"],
                                   **{c: m[c] / one[c] for c in ratio_keys}})
        write_csv(os.path.join(args.out, "foundation_ratio.csv"), ratios, ["particles", "ranks"] + ratio_keys)
    plot(medians, os.path.join(args.out, "foundation.png"), info)

    # markdown for docs/performance.md
    print("\n| particles | ranks | steps | neighbours | state | halo | migrate | motion | output per file "
          "| total per step | memory |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for m in medians:
        print(f"| {m['particles']} | {m['ranks']} | {m['steps']} | {fmt_us(m['neighbours_s_per_particle_step'])} "
              f"| {fmt_us(m['state_s_per_particle_step'])} | {fmt_us(m['halo_s_per_particle_step'])} "
              f"| {fmt_us(m['migrate_s_per_particle_step'])} | {fmt_us(m['motion_s_per_particle_step'])} "
              f"| {fmt_us(m['output_s_per_particle_write'])} | {m['total_s_per_step']:.3g} s "
              f"| {m['memory_bytes_per_particle']:.0f} B |")
    if ratios:
        print("\n2-rank / 1-rank ratio of the medians (time: < 1 is faster):")
        print("| particles | neighbours | state | halo | migrate | output | total per step | memory |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|")
        for r in ratios:
            print(f"| {r['particles']} | {r['neighbours_s_per_particle_step']:.2f} "
                  f"| {r['state_s_per_particle_step']:.2f} | {r['halo_s_per_particle_step']:.2f} "
                  f"| {r['migrate_s_per_particle_step']:.2f} | {r['output_s_per_particle_write']:.2f} "
                  f"| {r['total_s_per_step']:.2f} | {r['memory_bytes_per_particle']:.2f} |")
    for ranks in rank_counts:
        pts = sorted((m["particles"], m["memory_bytes_total"]) for m in medians if m["ranks"] == ranks)
        if len(pts) >= 2:
            slope = (pts[-1][1] - pts[0][1]) / (pts[-1][0] - pts[0][0])
            print(f"marginal memory, {ranks} rank(s): {slope:.0f} B/particle "
                  f"(peak RSS, {pts[0][0]} -> {pts[-1][0]} particles); "
                  f"fixed part {(pts[0][1] - slope * pts[0][0]) / 2**20:.0f} MiB")
    print(f"\nbenchmark wall time {bench_wall:.0f} s; load average at end "
          f"{open('/proc/loadavg').read().split()[:3]}")
    print(f"wrote {args.out}/foundation.csv, foundation_runs.csv, foundation_ratio.csv, foundation.png")


if __name__ == "__main__":
    main()
