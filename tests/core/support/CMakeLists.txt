# Test support for the 3-D core's acceptance tests and reports on the simulated rig: renders made in-process
# and cached on disk, the rig calibrated from the sim's calibration shots, the truth rig as a views::Rig and
# errors against the scenes' analytic truth.
if(TARGET mvhsi_sim)
  add_library(mvhsi_test_sim_support STATIC sim_support.cpp sim_calibration.cpp truth_errors.cpp matched_errors.cpp)
  target_link_libraries(mvhsi_test_sim_support PUBLIC mvhsi_sim mvhsi_views mvhsi_io mvhsi_metrology mvhsi_recon
    nlohmann_json::nlohmann_json mvhsi_build_flags)
endif()

# Skin-like patches through the rig's band weights, for the oximetry's accuracy test and report.
if(TARGET mvhsi_sim)
  add_library(mvhsi_test_skin_patches STATIC skin_patches.cpp)
  target_link_libraries(mvhsi_test_skin_patches PUBLIC mvhsi_sim mvhsi_oximetry mvhsi_build_flags)
endif()

# Rectified pairs with exact dense disparity and the metrics that score a disparity map against them, for the
# stereo tests and bench/stereo (not shipped: the library has no use for them).
add_library(mvhsi_test_stereo_support STATIC synthetic_pair.cpp disparity_metrics.cpp)
target_link_libraries(mvhsi_test_stereo_support PUBLIC mvhsi_base ${OpenCV_LIBS} mvhsi_build_flags)
target_include_directories(mvhsi_test_stereo_support SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# The wound model with its StO2 truth and the scores of a shown StO2 map (bench/oximetry/sto2_map_report and
# the tissue-map test).
if(TARGET mvhsi_sim)
  add_library(mvhsi_test_sto2_scene STATIC sto2_map_scene.cpp)
  target_link_libraries(mvhsi_test_sto2_scene PUBLIC mvhsi_sim mvhsi_oximetry mvhsi_io mvhsi_build_flags)
endif()
