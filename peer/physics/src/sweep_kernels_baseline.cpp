// The sweep for the x86-64 baseline (SSE2).
#define MEMBRANE_KERNEL_NAMESPACE baseline
#include "sweep_kernels.inc"
