// SPDX-License-Identifier: Apache-2.0
// main() of every test binary: GoogleMock/GoogleTest plus the two paths tests use to find sources and built
// programs. They come from the build (compile definitions) unless the environment already sets them, so a
// test binary also runs by hand outside ctest.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

int main(int argc, char** argv) {
  ::setenv("MVHSI_SOURCE_DIR", MVHSI_TEST_SOURCE_DIR, /*overwrite=*/0);
  ::setenv("MVHSI_BUILD_DIR", MVHSI_TEST_BUILD_DIR, /*overwrite=*/0);
  ::testing::InitGoogleMock(&argc, argv);
  return RUN_ALL_TESTS();
}
