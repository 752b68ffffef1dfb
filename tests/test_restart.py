"""Restart: 20 steps straight equal 10 steps + restart + 10 steps, bit for bit, on 1 and 2 ranks, with
repartitioning active; steps.csv and the XDMF history carry on across the restart; a restart on a
different rank count repartitions and still gives the same particles; an ISPH run with a force probe
continues bit for bit, its probes/<name>.csv included, when every step builds its own preconditioners,
and to solver tolerance with the default preconditioner reuse; a run cut by -wall_time_limit ends near its
budget (within the second a shared machine needs) with its fields and checkpoint written and continues
from it bit for bit."""
import os
import re
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib

SCENE = ["-dim", "2", "-dx", "0.01", "-domain_lo", "-0.05,-0.05", "-domain_hi", "0.65,0.65", "-wall_box_0",
         "0,0,0.6,0.6", "-wall_box_0_faces", "xlo,xhi,ylo", "-fluid_box_0", "0.1,0.05,0.4,0.3", "-motion", "rotation",
         "-motion_center", "0.25,0.3", "-motion_omega", "6", "-repartition_threshold", "1.02", "-dt", "0.004",
         "-output_interval", "0.008"]


def compare(a, b):
    keys = [k for k in a if k != "attrs"]
    return all(np.array_equal(a[k], b[k]) for k in keys) and a["attrs"]["step"] == b["attrs"]["step"]


def main():
    results = []
    for ranks in (1, 2):
        straight, chunked = lib.scratch(f"straight{ranks}"), lib.scratch(f"chunked{ranks}")
        lib.run(SCENE + ["-t_end", "0.08", "-output_dir", straight], ranks=ranks)
        lib.run(SCENE + ["-t_end", "0.04", "-output_dir", chunked], ranks=ranks)
        proc = lib.run(SCENE + ["-t_end", "0.08", "-output_dir", chunked, "-restart",
                                os.path.join(chunked, "checkpoint.h5")], ranks=ranks)
        a, b = lib.read_step(straight), lib.read_step(chunked)
        results.append((f"np{ranks}: restart run reports its start", "restarted at step 10" in proc.stdout))
        results.append((f"np{ranks}: last step is 20 in both", a["attrs"]["step"] == 20 and b["attrs"]["step"] == 20))
        results.append((f"np{ranks}: 20 straight == 10 + restart + 10, every field bit for bit", compare(a, b)))
        mid = lib.read_step(straight, "000010"), lib.read_step(chunked, "000010")
        results.append((f"np{ranks}: step 10 identical too", compare(*mid)))
        results.append((f"np{ranks}: output history continues", lib.steps(straight) == lib.steps(chunked)))
        rows = open(os.path.join(chunked, "steps.csv")).read().split("\n")[1:]
        got = [int(r.split(",")[0]) for r in rows if r]
        results.append((f"np{ranks}: steps.csv holds steps 1..20 once each", got == list(range(1, 21))))
        if ranks == 2:
            repartitions = proc.stdout.count("repartition at step")
            results.append((f"np2: repartitioning was active after the restart ({repartitions})", repartitions > 0))
    # a different rank count: partition rebuilt, same particles (not bitwise: summation order changes)
    other = lib.scratch("other_ranks")
    lib.run(SCENE + ["-t_end", "0.04", "-output_dir", other], ranks=2)
    lib.run(SCENE + ["-t_end", "0.08", "-output_dir", other, "-restart", os.path.join(other, "checkpoint.h5")], ranks=1)
    a, b = lib.read_step(straight), lib.read_step(other)
    results.append(("2 -> 1 ranks: same ids and positions", np.array_equal(a["id"], b["id"])
                    and np.array_equal(a["position"], b["position"])))
    # the domain is stored in the checkpoint: a restart needs only -restart and the run's own options
    no_domain = [v for i, v in enumerate(SCENE) if SCENE[i] not in ("-domain_lo", "-domain_hi")
                 and (i == 0 or SCENE[i - 1] not in ("-domain_lo", "-domain_hi"))]
    third = lib.scratch("no_domain")
    lib.run(SCENE + ["-t_end", "0.04", "-output_dir", third], ranks=2)
    lib.run(no_domain + ["-t_end", "0.08", "-output_dir", third, "-restart", os.path.join(third, "checkpoint.h5")],
            ranks=2)
    results.append(("restart without -domain_lo/-domain_hi takes the checkpoint's domain",
                    compare(lib.read_step(straight), lib.read_step(third))))
    # the ISPH step with a force probe: fields and probes/<name>.csv continue bit for bit when every step
    # builds its own preconditioners; with the default reuse across steps (-visc_pc_reuse,
    # -ppe_pc_reuse) a restart builds fresh ones where the straight run reuses older ones, so the runs
    # agree to solver tolerance: within 100 rtol (dx, g dt, rho g H, probe force), rtol 1e-6 the default of
    # both solves in this Newtonian tank, as the rank-independence tests take it (measured with pressure
    # rtol 1e-6, session 31: 1.0e-6 dx, 5.1e-6 g dt, 1.3e-6 rho g H, 2.7e-6; with 1e-8, before: 7.5e-8,
    # 3.0e-7, 2.1e-7, 2.9e-7)
    reuse_limit = 100 * lib.NEWTONIAN_RTOL
    tank = ["-dim", "2", "-dx", "0.02", "-nu", "0.01", "-domain_lo", "-0.07,-0.07", "-domain_hi", "0.47,0.4",
            "-wall_box_0", "0,0,0.4,0.3", "-wall_box_0_faces", "xlo,ylo", "-solid_box_0", "0.4,-0.06,0.46,0.3",
            "-solid_box_0_kind", "structure", "-fluid_box_0", "0,0,0.4,0.2", "-dt", "0.01", "-output_interval", "0.05"]
    no_reuse = ["-visc_pc_reuse", "1", "-ppe_pc_reuse", "1"]
    straight_runs = {}
    for label, extra in (("rebuilt every step", no_reuse), ("default reuse", [])):
        straight, chunked = lib.scratch("isph_straight"), lib.scratch("isph_chunked")
        straight_runs[label] = straight
        lib.run(tank + extra + ["-t_end", "0.1", "-output_dir", straight], ranks=2)
        lib.run(tank + extra + ["-t_end", "0.05", "-output_dir", chunked], ranks=2)
        lib.run(tank + extra + ["-t_end", "0.1", "-output_dir", chunked, "-restart",
                                os.path.join(chunked, "checkpoint.h5")], ranks=2)
        probe = [np.loadtxt(os.path.join(d, "probes", "solid_box_0.csv"), delimiter=",", skiprows=1)
                 for d in (straight, chunked)]
        a, b = lib.read_step(straight), lib.read_step(chunked)
        if extra:
            text = [open(os.path.join(d, "probes", "solid_box_0.csv")).read() for d in (straight, chunked)]
            results.append((f"ISPH with a probe, {label}: 10 steps straight == 5 + restart + 5, fields bit for bit",
                            compare(a, b)))
            results.append((f"ISPH, {label}: probes/solid_box_0.csv identical ({len(probe[0])} rows)",
                            text[0] == text[1] and len(probe[0]) == 10))
            continue
        dx, g_dt, rho_g_h = 0.02, 9.81 * 0.01, 1000.0 * 9.81 * 0.2
        dev = {"position": np.abs(a["position"] - b["position"]).max() / dx,
               "velocity": np.abs(a["velocity"] - b["velocity"]).max() / g_dt,
               "pressure": np.abs(a["pressure"] - b["pressure"]).max() / rho_g_h,
               "probe": np.abs(probe[0][:, 1] - probe[1][:, 1]).max() / np.abs(probe[0][:, 1]).max()}
        print("ISPH restart, default reuse, largest differences:",
              ", ".join(f"{k} {v:.2g}" for k, v in dev.items()))
        results.append((f"ISPH with a probe, {label}: 10 steps straight == 5 + restart + 5 within {reuse_limit:.0e} "
                        "(dx, g dt, rho g H, probe force)",
                        a["attrs"]["step"] == b["attrs"]["step"] and np.array_equal(a["id"], b["id"])
                        and all(v <= reuse_limit for v in dev.values()) and len(probe[1]) == 10))
    # a checkpoint without the viscous guess's field (written with -visc_guess velocity, as by a version
    # before it) restarts with the default guess: from v^n at the first step, so to solver tolerance
    older = lib.scratch("isph_without_guess_field")
    lib.run(tank + no_reuse + ["-t_end", "0.05", "-output_dir", older, "-visc_guess", "velocity"], ranks=2)
    proc = lib.run(tank + no_reuse + ["-t_end", "0.1", "-output_dir", older, "-restart",
                                      os.path.join(older, "checkpoint.h5")], ranks=2, check=False)
    a, b = lib.read_step(straight_runs["rebuilt every step"]), lib.read_step(older)
    dev = np.abs(a["velocity"] - b["velocity"]).max() / (9.81 * 0.01)
    results.append((f"restart from a checkpoint without viscous_rate: exit {proc.returncode}, step "
                    f"{b['attrs']['step']}, velocity within {dev:.1e} g dt <= 1e-6 of the straight run",
                    proc.returncode == 0 and b["attrs"]["step"] == 10 and dev <= 1e-6))
    results += wall_time_limit_chunks()
    return lib.report(results)


def wall_time_limit_chunks():
    """A run cut by -wall_time_limit ends near its budget with exit 0, its last step's fields and a
    checkpoint written, and continues from it bit for bit: the chunks of a batch job with a time limit."""
    limit = 2.0
    # 10,000 steps: tens of seconds on any machine, so the limit must cut the run
    scene = SCENE + ["-log_interval", "1000"]
    cut = lib.scratch("wall_limit_cut")
    start = time.monotonic()
    proc = lib.run(scene + ["-t_end", "40", "-output_dir", cut, "-wall_time_limit", str(limit)], ranks=2)
    outside = time.monotonic() - start
    found = re.search(r"stopped by -wall_time_limit \S+ s after ([0-9.]+) s \(decided after ([0-9.]+) s, keeping "
                      r"([0-9.]+) s .*\): step (\d+), t ([0-9.e+-]+)", proc.stdout)
    results = [("-wall_time_limit 2: the run says it stopped by the limit, exit 0", found is not None)]
    if not found:
        print(proc.stdout[-2000:])
        return results
    inside, decided, kept = (float(found.group(k)) for k in (1, 2, 3))
    step, t_cut = int(found.group(4)), float(found.group(5))
    rows = lib.steps_csv(cut)
    last = lib.read_step(cut)
    # The rule keeps about 0.15 s here (twice a step and the writes): a run that ignored the limit would go on
    # for tens of seconds, one that kept far too much would stop early. The second of slack either side is
    # for the shared machine: a hiccup in the last step or the final writes is not the rule's fault (CI once
    # took 2.4 s).
    results.append((f"the run ended within 1 s of its {limit} s budget by its own clock: after {inside:.2f} s "
                    f"(decided after {decided:.2f} s, keeping {kept:.2f} s); {outside:.1f} s with mpirun's start "
                    "and end (<= limit + 4 s)", limit - 1.0 <= inside <= limit + 1.0 and outside <= limit + 4.0))
    results.append((f"cut at step {step} (t {t_cut:g} of 40 s): steps.csv ends there and the last step file is it",
                    int(rows[-1]["step"]) == step and last["attrs"]["step"] == step and 0 < t_cut < 40))
    # the next chunk, to a t_end a few steps on, against one straight run to the same time
    t_end = f"{t_cut + 0.04:.6g}"
    lib.run(scene + ["-t_end", t_end, "-output_dir", cut, "-restart", os.path.join(cut, "checkpoint.h5")], ranks=2)
    straight = lib.scratch("wall_limit_straight")
    lib.run(scene + ["-t_end", t_end, "-output_dir", straight], ranks=2)
    got = [int(r["step"]) for r in lib.steps_csv(cut)]
    results.append((f"cut + restart == straight to t = {t_end} s, every field bit for bit, steps.csv 1..{step + 10} once",
                    compare(lib.read_step(straight), lib.read_step(cut)) and got == list(range(1, step + 11))))
    return results


if __name__ == "__main__":
    sys.exit(main())
