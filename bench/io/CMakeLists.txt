# tiff_codec_report: each TIFF of a capture re-encoded with every lossless codec/level/predictor (bytes, time,
# round trip); a report, not a timing benchmark.
add_executable(tiff_codec_report tiff_codec_report.cpp)
target_link_libraries(tiff_codec_report PRIVATE mvhsi_io mvhsi_build_flags)
