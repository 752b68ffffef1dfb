#pragma once
// The wall-clock budget of a run (-wall_time_limit), for batch jobs with a time limit: the run ends at
// the last step boundary that leaves room to finish cleanly (fields and checkpoint.h5 written, so the
// next job continues with -restart) instead of being killed mid-step, losing everything since its
// last checkpoint. Like GROMACS's -maxh.
//
// The caller decides after the step's own regular writes, so the room covers only what is to come.
// The room kept in hand is twice the slowest of the last kWindow steps (a step may be slower than any
// recent one: a dt retry redoes it at half the dt) plus what the last field output and the last
// checkpoint took to write; before the first checkpoint, twice the output's time (a checkpoint holds
// every field, about 1.5 times the bytes of a step file in the 3D flume). Times are seconds of the
// caller's clock (MPI_Wtime); no MPI here: the caller makes the decision collective.
#include <array>
#include <cstddef>

namespace granular_isph {

class WallClockBudget {
public:
  static constexpr std::size_t kWindow = 10;

  // limit: seconds from `start`; 0 = no limit.
  WallClockBudget(double limit, double start) : limit_(limit), start_(start) {}

  void recordStep(double seconds);
  void recordOutput(double seconds) { output_ = seconds; }
  void recordCheckpoint(double seconds) { checkpoint_ = seconds; }

  bool limited() const { return limit_ > 0; }
  double limit() const { return limit_; }
  double elapsed(double now) const { return now - start_; }
  // the seconds kept in hand for one more step and the final writes
  double reserve() const;
  // whether another step still fits: elapsed + reserve <= limit (always true without a limit)
  bool roomForAnotherStep(double now) const { return !limited() || elapsed(now) + reserve() <= limit_; }

private:
  double limit_, start_;
  std::array<double, kWindow> recent_{}; // the last steps' times, a ring
  std::size_t recorded_ = 0;
  double output_ = 0.0, checkpoint_ = -1.0; // < 0: no checkpoint written yet
};

} // namespace granular_isph
