// The sweep for AVX2 (this file is compiled with -mavx2 and nothing else: no FMA, so results
// are the baseline's bit for bit). Used only where the CPU has AVX2.
#define MEMBRANE_KERNEL_NAMESPACE avx2
#include "sweep_kernels.inc"
