// The embedded pairs' stage loops for AVX2 (compiled with -mavx2 and nothing else: no FMA, so the
// results are the baseline's bit for bit). Used only where the CPU has AVX2.
#define MEMBRANE_KERNEL_NAMESPACE avx2
#include "stage_kernels.inc"
