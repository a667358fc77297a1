# mvhsi_metrology: plane and cylinder fits, the axial-resolution series, corner metrology on multiview
# shots, wound measurement on meshes.
add_library(mvhsi_metrology fit.cpp axial.cpp wound.cpp corners.cpp)
target_link_libraries(mvhsi_metrology PUBLIC mvhsi_recon mvhsi_views mvhsi_calib opencv_core opencv_imgproc Eigen3::Eigen)
