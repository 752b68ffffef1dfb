"""More ranks than CI has cores (3 and 4, oversubscribed): the 3D pipe (input/poiseuille_3d_newtonian.opts,
6,372 particles) for 30 steps must finish and equal the 1-rank run to solver tolerance (100 rtol u_max,
as the 2D rank test). Particles migrate between some of the ranks in these steps, so the ranks'
local sizes change on some ranks only: the solvers' KSP reset (collective) was called on the changed
ranks alone, and every 3D run on 3 or more ranks hung at the first such step (step 3 here) in the next
solve's first collective. A hang shows here as a timeout."""
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import gisph_testlib as lib

CASE = os.path.join(lib.INPUT_DIR, "poiseuille_3d_newtonian.opts")
F, NU, R = 1000.0 / 0.6 / 1000.0, 0.1, 0.065
UMAX = F * R**2 / (4 * NU)
RTOL = lib.NEWTONIAN_RTOL
STEPS = 30


def main():
    results = []
    outs = {}
    for ranks in (1, 3, 4):
        outs[ranks] = lib.scratch(f"many_ranks_np{ranks}")
        options = ["-options_file", CASE, "-max_steps", str(STEPS), "-output_interval", "0",
                   "-log_interval", "1000", "-output_dir", outs[ranks]]
        try:
            proc = lib.run(options, ranks=ranks, check=False, timeout=240)
            finished = proc.returncode == 0
        except subprocess.TimeoutExpired:
            finished = False
        results.append((f"{ranks} rank(s): {STEPS} steps finish within 240 s", finished))
        if not finished:
            return lib.report(results)
    reference = lib.read_step(outs[1])
    for ranks in (3, 4):
        got = lib.read_step(outs[ranks])
        same_ids = np.array_equal(reference["id"], got["id"]) if "id" in reference else True
        diff = np.max(np.abs(reference["velocity"] - got["velocity"])) / UMAX
        limit = 100 * RTOL
        results.append((f"{ranks} ranks equal 1 rank: max velocity difference {diff:.1e} u_max <= {limit:.0e}",
                        same_ids and diff <= limit))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
