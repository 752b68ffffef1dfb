#include "granular_isph/wall_clock_budget.hpp"

#include <algorithm>

namespace granular_isph {

void WallClockBudget::recordStep(double seconds) {
  recent_[recorded_ % kWindow] = seconds;
  ++recorded_;
}

double WallClockBudget::reserve() const {
  const std::size_t n = std::min(recorded_, kWindow);
  const double slowest = n ? *std::max_element(recent_.begin(), recent_.begin() + n) : 0.0;
  const double checkpoint = checkpoint_ >= 0 ? checkpoint_ : 2.0 * output_;
  return 2.0 * slowest + output_ + checkpoint;
}

} // namespace granular_isph
