# mvhsi_io: file formats of the 3-D core (PLY, OBJ, TIFF via libtiff, JSON helpers).
add_library(mvhsi_io ply.cpp obj.cpp tiff.cpp json.cpp image.cpp)
target_link_libraries(mvhsi_io PUBLIC mvhsi_base opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json PRIVATE TIFF::TIFF)
