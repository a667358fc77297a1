# tiff_codec_report: each TIFF of a capture re-encoded with every lossless codec/level/predictor (bytes, time,
# round trip); a report, not a timing benchmark.
add_executable(tiff_codec_report tiff_codec_report.cpp)
target_link_libraries(tiff_codec_report PRIVATE mvhsi_io mvhsi_build_flags)
# recompress_capture: an old (uncompressed) capture re-encoded as the capture store writes frames now.
add_executable(recompress_capture recompress_capture.cpp)
target_link_libraries(recompress_capture PRIVATE mvhsi_io mvhsi_build_flags nlohmann_json::nlohmann_json)
# output_write_report: what writing each processed TIFF and PLY costs, in two processed/ directories.
add_executable(output_write_report output_write_report.cpp)
target_link_libraries(output_write_report PRIVATE mvhsi_io mvhsi_build_flags)
