#!/usr/bin/env bash
# Two binaries (or one binary with two option sets) timed at the same time, one on each core, then
# with the cores swapped: on a shared machine whose speed drifts by tens of per cent within minutes,
# a pair run together sees the same drift, and the swap cancels a core that is slower than the other.
#
#   tools/bench_ab.sh BINARY_A BINARY_B [STEPS]        (A_OPTS / B_OPTS: extra options of either)
#
# Case: the 200k sloshing tank on 1 rank (input/hydrostatic_3d.opts scaled as in tools/bench_isph.py,
# -fluid_box_0_velocity 0.1,0,0), STEPS steps (default 14). Prints per run (A0 = A on core 0, ...):
# the median step of steps 5.. (steady), the mean step, the Motion stage's mean MatMult time, both over
# that MatMult, and the mean viscous and PPE iterations a step. Outputs in /tmp/bench_ab_<run>/.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$here/tools/mpi_env.sh"
a=$1 b=$2 steps=${3:-14}
case_opts=(-options_file "$here/input/hydrostatic_3d.opts" -wall_box_0 0,0,0,0.68,0.68,0.40
  -fluid_box_0 0,0,0,0.68,0.68,0.34 -domain_hi 0.71,0.71,0.42 -fluid_box_0_velocity 0.1,0,0
  -output_interval 100 -log_interval 100000 -t_end 10 -max_steps "$steps")
run() { # binary core name extra-options...
  local binary=$1 core=$2 name=$3
  shift 3
  taskset -c "$core" "$binary" "${case_opts[@]}" "$@" -output_dir "/tmp/bench_ab_$name" \
    -log_view ":/tmp/bench_ab_$name.txt" >"/tmp/bench_ab_$name.log" 2>&1
}
read -r -a a_opts <<<"${A_OPTS:-}"
read -r -a b_opts <<<"${B_OPTS:-}"
run "$a" 0 A0 "${a_opts[@]}" &
run "$b" 1 B1 "${b_opts[@]}" &
wait
run "$a" 1 A1 "${a_opts[@]}" &
run "$b" 0 B0 "${b_opts[@]}" &
wait
for name in A0 B1 A1 B0; do
  /usr/bin/python3 - "/tmp/bench_ab_$name.txt" "/tmp/bench_ab_$name/steps.csv" "$name" <<'EOF'
import csv, re, statistics, sys
stage, matmult = None, None
for line in open(sys.argv[1]):
    m = re.match(r"--- Event Stage (\d+): (\w+)", line)
    if m:
        stage = m.group(2)
        continue
    p = line.split()
    if stage == "Motion" and p and p[0] == "MatMult":
        matmult = float(p[3]) / int(p[1])
rows = list(csv.DictReader(open(sys.argv[2])))
wall = [float(r["wall_seconds"]) for r in rows]
steady, mean = statistics.median(wall[4:]), sum(wall) / len(wall)
visc = sum(int(r["visc_its"]) for r in rows) / len(rows)
ppe = sum(int(r["ppe_its"]) for r in rows) / len(rows)
print(f"{sys.argv[3]}  steady {1e3 * steady:7.1f} ms  mean {1e3 * mean:7.1f} ms  MatMult {1e3 * matmult:6.2f} ms  "
      f"steady/MatMult {steady / matmult:6.1f}  mean/MatMult {mean / matmult:6.1f}  its visc {visc:.1f} ppe {ppe:.2f}")
EOF
done
