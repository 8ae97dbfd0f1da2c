// The butterfly passes for the baseline x86-64 instruction set (SSE2).
#define MEMBRANE_KERNEL_NAMESPACE baseline
#include "butterfly_kernels.inc"
