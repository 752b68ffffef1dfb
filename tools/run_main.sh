#!/usr/bin/env bash
# The README's main job: set up (install + build), then run a case on 2 ranks.
# Usage: tools/run_main.sh [case.opts] [extra options...]   (default case: input/default.opts)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$here/tools/setup.sh"
source "$here/tools/mpi_env.sh"
case_file="${1:-$here/input/default.opts}"
shift || true
ranks="${GRANULAR_ISPH_RANKS:-2}"
exec mpirun -n "$ranks" "$here/build/granular_isph" -options_file "$case_file" "$@"
