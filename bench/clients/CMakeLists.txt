# The protocol report's 3-D part on demo-size surfaces (a report of times and file sizes, not a timing
# benchmark; built with the benchmarks).
add_executable(report_3d_timing report_3d_timing.cpp)
target_link_libraries(report_3d_timing PRIVATE mvhsictl_report mvhsi_build_flags)
