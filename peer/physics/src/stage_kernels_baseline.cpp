// The embedded pairs' stage loops for the x86-64 baseline (SSE2), or whatever the target's default is.
#define MEMBRANE_KERNEL_NAMESPACE baseline
#include "stage_kernels.inc"
