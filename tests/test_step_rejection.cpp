// A runaway particle fails the ISPH step (docs/theory.md 9.7): with -cfl, a step in which a particle
// becomes far faster than any could (more than 4 x (the fastest before the step + g dt)) is redone
// with dt/2 up to -dt_retries times, and then reported as a failed step; with a fixed dt the step is
// the user's and only the speed limit stops it.
#include "granular_isph/errors.hpp"
#include "granular_isph/simulation.hpp"
#include "test_channel.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace granular_isph;

namespace {
// A periodic channel at rest under a weak body force; nu dt / dx^2 = 0.01, so the viscous step keeps
// a fast particle fast.
Config restingChannel(double cfl) {
  Config c = wallChannel(2, "rejection");
  c.nu = 1e-4;
  c.dt = 0.01;
  c.cfl = cfl;
  c.dt_retries = 2;
  return c;
}

// Gives the fluid particle nearest the channel's centre a speed of `speed` along x after the set-up
// has measured the fastest particle (0: at rest), as a state-dependent accident would in a step.
void kickCentralParticle(Simulation *s, double speed) {
  ParticleStore &st = s->store();
  const double *x = st.real(s->fields().position);
  double *v = st.real(s->fields().velocity);
  const std::int64_t *kind = st.integer(s->fields().kind);
  for (std::size_t i = 0; i < st.numOwned(); ++i)
    if (kind[i] == kFluid && std::fabs(x[3 * i] - 0.155) < 0.004 && std::fabs(x[3 * i + 1] - 0.105) < 0.004)
      v[3 * i] = speed;
}

// The program's error handler (main.cpp): a failed step returns its code on every rank instead of
// PETSc's traceback, which aborts a parallel run.
struct ProgramErrorHandler {
  ProgramErrorHandler() { installErrorHandler(); }
  ~ProgramErrorHandler() { PetscPopErrorHandler(); }
};
} // namespace

TEST(StepRejection, RunawayParticleIsRetriedThenReportedWithCfl) {
  ProgramErrorHandler handler;
  Simulation s(PETSC_COMM_WORLD, restingChannel(0.25));
  ASSERT_EQ(s.setUp(), 0);
  kickCentralParticle(&s, 10.0);
  // every retry starts again from the kicked state: the step fails after -dt_retries retries
  EXPECT_EQ(s.step(), kSolveFailed);
  EXPECT_EQ(s.clock().step, 0);
  EXPECT_DOUBLE_EQ(s.clock().dt, 0.01 / 4); // the last attempt: dt, dt/2, dt/4
}

TEST(StepRejection, FixedDtLeavesTheStepToTheSpeedLimit) {
  Simulation s(PETSC_COMM_WORLD, restingChannel(0.0));
  ASSERT_EQ(s.setUp(), 0);
  kickCentralParticle(&s, 10.0); // below the speed limit of this channel (18.5 m/s)
  EXPECT_EQ(s.step(), 0);
  EXPECT_EQ(s.clock().step, 1);
  EXPECT_GT(s.lastPressureReport().iterations, 0);
}
