// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "core/base/status.h"

namespace mvhsi {

// Incremental SHA-256 (OpenSSL EVP), hex output. Used for every file a capture or a result writes.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(std::string_view bytes);
  std::string hexDigest();  // finalises; the object must not be updated afterwards

 private:
  struct Ctx;
  std::unique_ptr<Ctx> ctx_;
};

std::string sha256Hex(std::string_view bytes);
StatusOr<std::string> sha256File(const std::filesystem::path& path);

}  // namespace mvhsi
