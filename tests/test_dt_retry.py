"""A step whose linear solve fails is redone from its start with half the dt (-dt_retries).

The failure is provoked deterministically: the 2D Poiseuille case (nu dt/dx^2 = 4) with the viscous
solve capped at -visc_ksp_max_it 12 and started from v^n (-visc_guess velocity). At dt = 1e-3 s the
block Jacobi-CG needs 13-24 iterations a component, at dt/2 and dt/4 fewer, so steps fail at dt and
pass at a retried dt. Asserted:
 - the run completes (exit 0); steps.csv's `retries` column is > 0 on some steps and each step's dt is
   the normal dt halved `retries` times (the next step returns to the normal dt);
 - the result is the same physics: the steady profile within 1 % of the analytic solution (centre and
   L2, the tolerance of test_poiseuille);
 - with -dt_retries 0 the same case stops at the first step the retrying run had to retry (step 2
   with the block SSOR swept across the ranks in colour order, step 1 before) with one line naming it and
   the viscous solve, and exit 2, and the initial output is intact;
 - -dt_retries outside [0, 10] is an input error naming the option."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tools"))
import gisph_testlib as lib
import poiseuille_check as pc

CASE = os.path.join(lib.INPUT_DIR, "poiseuille_2d_newtonian.opts")
DT = 1e-3  # the case file's -dt
# from v^n: the default guess (the last step's increment) needs fewer than 12 iterations at every step;
# at rtol 1e-8 (the Newtonian default, 1e-6, needs fewer than 12 at dt as well)
CAP = ["-visc_ksp_max_it", "12", "-visc_guess", "velocity", "-visc_ksp_rtol", "1e-8"]


def main():
    results = []
    out = lib.scratch("dt_retry")
    lib.run(["-options_file", CASE, *CAP, "-output_dir", out, "-log_interval", "100000"], ranks=2)
    s = lib.steps_columns(out)
    retried = s["retries"] > 0
    results.append((f"failed steps were retried: {int(retried.sum())} of {len(retried)} steps, up to "
                    f"{int(s['retries'].max())} retries", retried.any() and s["retries"].max() <= 3))
    expected = DT * 0.5 ** s["retries"]
    # the last two steps may share the remainder before t_end (chooseDt): compare the others
    body = slice(0, len(expected) - 2)
    worst = np.max(np.abs(s["dt"][body] - expected[body]) / expected[body])
    results.append((f"each step's dt is -dt halved `retries` times (worst relative difference {worst:.1e})",
                    worst < 1e-5))
    results.append((f"steps without a retry take the normal dt again ({int((~retried).sum())} steps)",
                    (~retried).any() and np.allclose(s["dt"][body][~retried[body]], DT)))
    e = pc.errors(out, steady=True)
    results.append((f"steady profile with retried steps: centre error {100 * e['centre_error']:.2f} %, L2 "
                    f"{100 * e['l2_error']:.2f} % <= 1 %", e["centre_error"] <= 0.01 and e["l2_error"] <= 0.01))
    # without retries the same case stops at the first failure, cleanly
    first_failure = int(s["step"][np.argmax(retried)])
    out = lib.scratch("dt_retry_off")
    proc = lib.run(["-options_file", CASE, *CAP, "-dt_retries", "0", "-output_dir", out], ranks=2, check=False)
    ours = [l for l in proc.stderr.splitlines() if l.startswith("granular_isph:")]
    results.append((f"-dt_retries 0 stops at the failed solve: exit {proc.returncode}, "
                    f"'{ours[0][:90] if ours else ''}...'",
                    proc.returncode == 2 and len(ours) == 1
                    and f"step {first_failure}: the visc solve failed" in ours[0]
                    and os.path.exists(os.path.join(out, "fields.xmf")) and len(lib.steps(out)) == 1))
    proc = lib.run(["-options_file", CASE, "-dt_retries", "11", "-output_dir", lib.scratch("dt_retry_bad")],
                   ranks=1, check=False)
    ours = [l for l in proc.stderr.splitlines() if l.startswith("granular_isph:")]
    results.append((f"-dt_retries 11 is refused: exit {proc.returncode}, '{ours[0] if ours else ''}'",
                    proc.returncode == 1 and len(ours) == 1 and "-dt_retries 11" in ours[0]))
    return lib.report(results)


if __name__ == "__main__":
    sys.exit(main())
