add_executable(mvhsictl main.cpp client.cpp output.cpp)
target_link_libraries(mvhsictl PRIVATE mvhsi_proto CLI11::CLI11 OpenSSL::Crypto fmt::fmt mvhsi_build_flags)
install(TARGETS mvhsictl RUNTIME DESTINATION bin)
