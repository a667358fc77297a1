// SPDX-License-Identifier: Apache-2.0
// SHA-256 of downloads, to check them against what the daemon lists (OpenSSL EVP).
#pragma once

#include <fmt/format.h>
#include <openssl/evp.h>

#include <string>

namespace mvhsi::ctl {

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new()) { EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr); }
  ~Sha256() { EVP_MD_CTX_free(ctx_); }
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const std::string& d) { EVP_DigestUpdate(ctx_, d.data(), d.size()); }
  std::string hex() {
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    EVP_DigestFinal_ex(ctx_, md, &n);
    std::string s;
    for (unsigned i = 0; i < n; ++i) s += fmt::format("{:02x}", md[i]);
    return s;
  }

 private:
  EVP_MD_CTX* ctx_;
};

}  // namespace mvhsi::ctl
