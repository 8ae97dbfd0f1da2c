// The second-order methods' passes for the x86-64 baseline (SSE2), or whatever the target's default is.
#define MEMBRANE_KERNEL_NAMESPACE baseline
#include "nystrom_kernels.inc"
