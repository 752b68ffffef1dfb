#include "granular_isph/neighbor_keep.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define GISPH_KEEP_AVX512 1
#endif

namespace granular_isph {

std::size_t keepInsideScalar(std::size_t m, const int *candidate, const double *q, double support2,
                             std::size_t i, std::size_t hits, int *hit_j, double *hit_r2) {
  // every candidate is written, and kept (the count advanced) inside the support: no branch to
  // mispredict on the candidates that are neighbours
  for (std::size_t k = 0; k < m; ++k) {
    const int jj = candidate[k];
    hit_j[hits] = jj;
    hit_r2[hits] = q[k];
    hits += (q[k] < support2) & (static_cast<std::size_t>(jj) != i);
  }
  return hits;
}

#ifdef GISPH_KEEP_AVX512
bool keepInsideAvx512Available() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
}

// Compiled for AVX-512 by this function's attribute alone, so the rest of the program stays generic
// (GCC 12 miscompiles some constant vectors at 512 bits: docs/performance.md). The kept candidates are
// compressed in registers and stored whole: a compress straight to memory is microcoded and slow on
// AMD Zen 4. The scalar loop was a third of the search.
__attribute__((target("avx512f,avx512vl"))) std::size_t keepInsideAvx512(std::size_t m, const int *candidate,
                                                                         const double *q, double support2,
                                                                         std::size_t i, std::size_t hits,
                                                                         int *hit_j, double *hit_r2) {
  const __m512d limit = _mm512_set1_pd(support2);
  const __m256i self = _mm256_set1_epi32(static_cast<int>(i));
  std::size_t k = 0;
  for (; k + 8 <= m; k += 8) {
    const __m512d r2 = _mm512_loadu_pd(q + k);
    const __m256i j = _mm256_loadu_si256(reinterpret_cast<const __m256i *>(candidate + k));
    const __mmask8 keep = _mm512_cmp_pd_mask(r2, limit, _CMP_LT_OQ) & _mm256_cmpneq_epi32_mask(j, self);
    _mm512_storeu_pd(hit_r2 + hits, _mm512_maskz_compress_pd(keep, r2));
    _mm256_storeu_si256(reinterpret_cast<__m256i *>(hit_j + hits), _mm256_maskz_compress_epi32(keep, j));
    hits += static_cast<std::size_t>(__builtin_popcount(keep));
  }
  return keepInsideScalar(m - k, candidate + k, q + k, support2, i, hits, hit_j, hit_r2);
}
#else
bool keepInsideAvx512Available() {
  return false;
}

std::size_t keepInsideAvx512(std::size_t m, const int *candidate, const double *q, double support2,
                             std::size_t i, std::size_t hits, int *hit_j, double *hit_r2) {
  return keepInsideScalar(m, candidate, q, support2, i, hits, hit_j, hit_r2);
}
#endif

} // namespace granular_isph
