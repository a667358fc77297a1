# mvhsi_stereo: rectified-pair matching behind StereoMatcher ("ncc", "opencv-bm", "opencv-sgbm"), the
# slanted-window refinement and PFM disparity I/O. Synthetic pairs with ground truth and their accuracy
# metrics serve only tests and benchmarks: they are test support (tests/core/support).
add_library(mvhsi_stereo
  stereo_matcher.cpp
  matcher_validation.cpp
  ncc_matcher.cpp
  ncc_kernel_dispatch.cpp
  ncc_kernel_generic.cpp
  ncc_kernel_avx2.cpp
  ncc_kernel_avx512.cpp
  opencv_matchers.cpp
  disparity_io.cpp
  surface_refine.cpp)
target_link_libraries(mvhsi_stereo PUBLIC mvhsi_base ${OpenCV_LIBS})
target_include_directories(mvhsi_stereo SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# The NCC kernel is built once per instruction set and chosen at run time (ncc_kernel_dispatch.cpp), so the
# default build still runs on any x86-64. FMA contraction is allowed only in these files (ISO C++ mode
# turns it off by default); the tests compare the kernels with each other.
set_source_files_properties(ncc_kernel_generic.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=fast")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(ncc_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=fast")
  set_source_files_properties(ncc_kernel_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512vl;-mavx512bw;-mavx512dq;-mavx2;-mfma;-ffp-contract=fast")
endif()
