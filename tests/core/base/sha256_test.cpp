// SPDX-License-Identifier: Apache-2.0
#include "core/base/sha256.h"

#include <gtest/gtest.h>

namespace mvhsi {
namespace {

TEST(Sha256, MatchesKnownVectors) {
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  Sha256 h;
  h.update("a");
  h.update("bc");
  EXPECT_EQ(h.hexDigest(), sha256Hex("abc"));
}

TEST(Sha256, MissingFileIsNotFound) {
  EXPECT_EQ(sha256File("/nonexistent/mvhsi/file").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace mvhsi
