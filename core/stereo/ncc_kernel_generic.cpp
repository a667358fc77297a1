// SPDX-License-Identifier: Apache-2.0
// NCC kernel for the generic instruction set (compile flags in CMakeLists.txt); see ncc_kernel_impl.inc.
#include <immintrin.h>

#include <cstdint>

#include "core/stereo/ncc_kernel.h"

#define NCC_VL 4
#define NCC_FN nccKernelsGeneric
#include "core/stereo/ncc_kernel_impl.inc"
