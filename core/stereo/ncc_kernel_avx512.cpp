// SPDX-License-Identifier: Apache-2.0
// NCC kernel for the avx512 instruction set (compile flags in CMakeLists.txt); see ncc_kernel_impl.inc.
#include <immintrin.h>

#include <cstdint>

#include "core/stereo/ncc_kernel.h"

#define NCC_VL 16
#define NCC_FN nccKernelsAvx512
#include "core/stereo/ncc_kernel_impl.inc"
