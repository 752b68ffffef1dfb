#pragma once
// GISPH_AVX2_CLONES before a function with a vectorisable loop: on x86-64 the compiler builds it twice,
// for AVX2 and for the generic instruction set, and the loader picks the one the CPU runs. No fused
// multiply-adds in either (AVX2 does not imply FMA), so both give the same bits. Elsewhere (ARM) it is
// the plain function.
#if defined(__x86_64__) && defined(__GNUC__)
#define GISPH_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define GISPH_AVX2_CLONES
#endif
