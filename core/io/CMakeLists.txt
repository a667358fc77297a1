# mvhsi_io: file formats of the 3-D core (PLY, OBJ, TIFF via libtiff, JSON helpers, the safety checks before OpenCV YAML).
add_library(mvhsi_io ply.cpp obj.cpp tiff.cpp json.cpp image.cpp opencv_yaml.cpp)
target_link_libraries(mvhsi_io PUBLIC mvhsi_base opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json PRIVATE TIFF::TIFF
  yaml-cpp)  # checks a text's YAML structure before OpenCV's FileStorage parses it (opencv_yaml.h)
