#pragma once
// Which instruction-set build of a kernel to run (the butterfly passes here, the membrane's
// sweep in peer/physics): AVX2 where the CPU has it. The builds give the same bits; this only
// picks the faster one.

namespace membrane::geometry {

inline bool cpuHasAvx2() {
#if defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

// Fused multiply-add (the butterfly's AVX2 build uses it; every AVX2 CPU so far has it too).
inline bool cpuHasFma() {
#if defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("fma");
  return has;
#else
  return false;
#endif
}

}  // namespace membrane::geometry
