// SPDX-License-Identifier: Apache-2.0
// Bearer tokens: a name, a role and the SHA-256 of the token, one line each in a private file
// (`mvhsid token add|list|revoke`, docs/security.md). Tokens are 256 random bits, so a plain SHA-256 is
// enough to keep the file from revealing them (no dictionary or brute force reaches a 256-bit secret; a slow
// KDF only helps low-entropy passwords). Lookups compare digests in constant time.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "daemon/auth/rpc_roles.h"

namespace mvhsi::daemon {

struct TokenEntry {
  std::string name;
  Role role = Role::Viewer;
  std::string sha256;   // hex digest of the token
  std::string created;  // UTC, ISO 8601
};

// A new token: "mvhsi_" and 43 base64url characters (32 bytes from OpenSSL's RAND_bytes).
StatusOr<std::string> newToken();
std::string tokenDigest(std::string_view token);
// Names: 1–64 of [A-Za-z0-9._@-] (pseudonymous handles, not people's names: docs/security.md).
Status checkTokenName(std::string_view name);

std::string formatTokens(const std::vector<TokenEntry>& entries);
StatusOr<std::vector<TokenEntry>> parseTokens(std::string_view text, const std::string& file);
// The file must not be readable or writable by other users nor writable by its group: PermissionDenied,
// saying why, otherwise. `what` names the file's job in the message ("tokens file").
Status checkPrivateFile(const std::filesystem::path& path, std::string_view what);
// Permission check, then parse.
StatusOr<std::vector<TokenEntry>> loadTokensFile(const std::filesystem::path& path);
// Atomically, mode 0600.
Status saveTokensFile(const std::filesystem::path& path, const std::vector<TokenEntry>& entries);

// `mvhsid token add|list|revoke`. add: a new token for a new name (AlreadyExists for a name in use); the
// file is created (mode 0600) if it does not exist; returns the token, which is stored only as its digest.
StatusOr<std::string> addToken(const std::filesystem::path& path, const std::string& name, Role role,
                               const std::string& created);
// NotFound naming the file when `name` has no token.
Status revokeToken(const std::filesystem::path& path, const std::string& name);

// The entry whose digest matches `token`; every entry is compared, each in constant time.
std::optional<TokenEntry> matchToken(const std::vector<TokenEntry>& entries, std::string_view token);

// The daemon's view of the tokens file. Each lookup checks whether the file changed (a token added or
// revoked takes effect on the next call) and re-reads it; a file that became unreadable or invalid refuses
// every token until it is fixed.
class TokenStore {
 public:
  static StatusOr<std::unique_ptr<TokenStore>> open(const std::filesystem::path& path);

  // std::nullopt: no such token. An error: the file cannot be used right now (message says why).
  StatusOr<std::optional<TokenEntry>> lookup(std::string_view token);
  const std::filesystem::path& path() const { return path_; }
  size_t size();

 private:
  struct Stamp {
    ino_t inode = 0;
    off_t size = 0;
    int64_t mtime_ns = 0;
    int64_t ctime_ns = 0;  // a chmod changes only this
    bool operator==(const Stamp&) const = default;
  };
  explicit TokenStore(std::filesystem::path path) : path_(std::move(path)) {}
  Status refresh();  // mutex_ held

  std::filesystem::path path_;
  std::mutex mutex_;
  Stamp stamp_;
  Status state_;
  std::vector<TokenEntry> entries_;
};

}  // namespace mvhsi::daemon
