#pragma once
// The neighbour search's innermost step (neighbors.cpp): of a contiguous run of m candidates with their
// squared distances q, keep those inside the support (q_k < support2) other than particle i itself,
// appended in their order to hit_j, hit_r2 from index hits; returns the new count. Both arrays need
// room for 8 entries beyond hits + m (the vector version stores whole registers).
#include <cstddef>

namespace granular_isph {

std::size_t keepInsideScalar(std::size_t m, const int *candidate, const double *q, double support2,
                             std::size_t i, std::size_t hits, int *hit_j, double *hit_r2);

// Whether this CPU runs keepInsideAvx512 (AVX-512 F and VL, checked at run time: the build itself is
// generic, docs/performance.md "AVX-512 at run time").
bool keepInsideAvx512Available();

// The same pairs as keepInsideScalar, eight candidates at a time; only where keepInsideAvx512Available().
std::size_t keepInsideAvx512(std::size_t m, const int *candidate, const double *q, double support2,
                             std::size_t i, std::size_t hits, int *hit_j, double *hit_r2);

} // namespace granular_isph
