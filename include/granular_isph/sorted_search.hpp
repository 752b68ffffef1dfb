#pragma once
// Searches of a sorted array that start from a hint: the neighbour search cuts each row of cells to the
// support once per particle, and consecutive particles of a cell cut the same rows a few places apart.
#include <cstdint>

namespace granular_isph {

// std::lower_bound(a + lo, a + hi, v) - a (the first place in [lo, hi) whose value is not below v),
// found by stepping from h, lo <= h <= hi: as many steps as places between h and the answer.
inline std::int64_t lowerBoundFrom(const double *a, std::int64_t lo, std::int64_t hi, std::int64_t h,
                                   double v) {
  if (h < hi && a[h] < v) {
    do ++h;
    while (h < hi && a[h] < v);
    return h;
  }
  while (h > lo && !(a[h - 1] < v)) --h;
  return h;
}

// std::upper_bound(a + lo, a + hi, v) - a (the first place whose value is above v), from h as above.
inline std::int64_t upperBoundFrom(const double *a, std::int64_t lo, std::int64_t hi, std::int64_t h,
                                   double v) {
  if (h < hi && !(v < a[h])) {
    do ++h;
    while (h < hi && !(v < a[h]));
    return h;
  }
  while (h > lo && v < a[h - 1]) --h;
  return h;
}

} // namespace granular_isph
