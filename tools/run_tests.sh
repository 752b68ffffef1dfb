#!/usr/bin/env bash
# The README's test command: set up (install + build), then run the whole ctest suite.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$here/tools/setup.sh"
source "$here/tools/mpi_env.sh"
cd "$here/build"
ctest --output-on-failure --timeout 900 "$@"
