# All third-party dependencies, found once, from Debian 12 packages only (see packages.txt and README.md).
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d flann)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(absl REQUIRED)
find_package(TIFF REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_program(MVHSI_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# StO2 figures: the colour bar's text in a real font (core/oximetry/render.cpp).
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

# Real-hardware backends. Each is built when its library is present, so a lab machine gets every driver.
pkg_check_modules(ARAVIS IMPORTED_TARGET aravis-0.8)
pkg_check_modules(GPHOTO2 IMPORTED_TARGET libgphoto2)
pkg_check_modules(GPIODCXX IMPORTED_TARGET libgpiodcxx)
pkg_check_modules(LIBUSB IMPORTED_TARGET libusb-1.0)
pkg_check_modules(LIBV4L2 IMPORTED_TARGET libv4l2)

if(MVHSI_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(MVHSI_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
