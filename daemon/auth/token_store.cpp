// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/token_store.h"

#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <sys/stat.h>

#include <algorithm>
#include <sstream>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

StatusOr<std::string> newToken() {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1)
    return absl::InternalError("OpenSSL's random generator failed; no token was made");
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  std::string out = "mvhsi_";
  uint32_t acc = 0;
  int bits = 0;
  for (unsigned char b : bytes) {
    acc = (acc << 8) | b;
    bits += 8;
    while (bits >= 6) {
      bits -= 6;
      out += kAlphabet[(acc >> bits) & 63];
    }
  }
  if (bits > 0) out += kAlphabet[(acc << (6 - bits)) & 63];
  OPENSSL_cleanse(bytes, sizeof bytes);
  return out;
}

std::string tokenDigest(std::string_view token) { return sha256Hex(token); }

Status checkTokenName(std::string_view name) {
  const bool ok_chars = std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
           c == '_' || c == '@' || c == '-';
  });
  if (name.empty() || name.size() > 64 || !ok_chars)
    return absl::InvalidArgumentError(fmt::format(
        "token name '{}' must be 1–64 characters of A-Z a-z 0-9 . _ @ - (a handle such as 'tech-07', not a "
        "person's name)",
        name));
  return OkStatus();
}

std::string formatTokens(const std::vector<TokenEntry>& entries) {
  std::string out =
      "# mvhsid bearer tokens: name role sha256(token) created. Managed by `mvhsid token add|list|revoke`;\n"
      "# keep this file private (mode 0600, readable by mvhsid only).\n";
  for (const auto& e : entries)
    out += fmt::format("{} {} {} {}\n", e.name, toString(e.role), e.sha256, e.created);
  return out;
}

StatusOr<std::vector<TokenEntry>> parseTokens(std::string_view text, const std::string& file) {
  std::vector<TokenEntry> out;
  std::istringstream in{std::string(text)};
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    TokenEntry e;
    std::string role, extra;
    fields >> e.name >> role >> e.sha256 >> e.created;
    const auto bad = [&](std::string_view why) {
      return absl::InvalidArgumentError(
          fmt::format("{}:{}: {} (lines are: name role sha256 created)", file, n, why));
    };
    if (e.created.empty() || (fields >> extra)) return bad("expected 4 fields");
    if (Status st = checkTokenName(e.name); !st.ok()) return bad(messageOf(st));
    auto r = parseRole(role);
    if (!r.ok()) return bad(messageOf(r.status()));
    e.role = *r;
    if (e.sha256.size() != 64 || e.sha256.find_first_not_of("0123456789abcdef") != std::string::npos)
      return bad("the digest must be 64 lowercase hex digits");
    for (const auto& o : out)
      if (o.name == e.name) return bad(fmt::format("the name '{}' appears twice", e.name));
    out.push_back(std::move(e));
  }
  return out;
}

Status checkPrivateFile(const fs::path& path, std::string_view what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return errno == ENOENT ? absl::NotFoundError(fmt::format("{} {} does not exist", what, path.string()))
                           : absl::PermissionDeniedError(fmt::format("{} {}: cannot stat it ({})", what,
                                                                     path.string(), strerror(errno)));
  if (!S_ISREG(st.st_mode))
    return absl::InvalidArgumentError(fmt::format("{} {} is not a regular file", what, path.string()));
  const unsigned mode = st.st_mode & 07777;
  if (mode & (S_IROTH | S_IWOTH | S_IWGRP))
    return absl::PermissionDeniedError(fmt::format(
        "{} {} has mode {:04o}: other users could {} it; make it private (chmod 600 {}, or 640 for a group "
        "that only reads it)",
        what, path.string(), mode, (mode & (S_IWOTH | S_IWGRP)) ? "rewrite" : "read", path.string()));
  return OkStatus();
}

StatusOr<std::vector<TokenEntry>> loadTokensFile(const fs::path& path) {
  MVHSI_RETURN_IF_ERROR(checkPrivateFile(path, "tokens file"));
  MVHSI_ASSIGN_OR_RETURN(const std::string text, readFile(path));
  return parseTokens(text, path.string());
}

Status saveTokensFile(const fs::path& path, const std::vector<TokenEntry>& entries) {
  return writeFileAtomic(path, formatTokens(entries), 0600);
}

StatusOr<std::string> addToken(const fs::path& path, const std::string& name, Role role,
                               const std::string& created) {
  MVHSI_RETURN_IF_ERROR(checkTokenName(name));
  std::vector<TokenEntry> entries;
  std::error_code ec;
  if (fs::exists(path, ec)) {
    MVHSI_ASSIGN_OR_RETURN(entries, loadTokensFile(path));
  }
  for (const auto& e : entries)
    if (e.name == name)
      return absl::AlreadyExistsError(
          fmt::format("{}: '{}' already has a token ({}, made {}); revoke it first to replace it",
                      path.string(), name, toString(e.role), e.created));
  MVHSI_ASSIGN_OR_RETURN(std::string token, newToken());
  entries.push_back({name, role, tokenDigest(token), created});
  MVHSI_RETURN_IF_ERROR(saveTokensFile(path, entries));
  return token;
}

Status revokeToken(const fs::path& path, const std::string& name) {
  MVHSI_ASSIGN_OR_RETURN(std::vector<TokenEntry> entries, loadTokensFile(path));
  const auto it = std::find_if(entries.begin(), entries.end(), [&](const auto& e) { return e.name == name; });
  if (it == entries.end())
    return absl::NotFoundError(fmt::format("{}: no token named '{}'", path.string(), name));
  entries.erase(it);
  return saveTokensFile(path, entries);
}

std::optional<TokenEntry> matchToken(const std::vector<TokenEntry>& entries, std::string_view token) {
  const std::string digest = tokenDigest(token);
  std::optional<TokenEntry> found;
  for (const auto& e : entries) {
    // Digests are all 64 characters; no early exit, so timing does not tell which entry matched.
    const bool same =
        e.sha256.size() == digest.size() && CRYPTO_memcmp(e.sha256.data(), digest.data(), digest.size()) == 0;
    if (same) found = e;
  }
  return found;
}

StatusOr<std::unique_ptr<TokenStore>> TokenStore::open(const fs::path& path) {
  std::unique_ptr<TokenStore> store(new TokenStore(path));
  std::lock_guard lock(store->mutex_);
  MVHSI_RETURN_IF_ERROR(store->refresh());
  return store;
}

Status TokenStore::refresh() {
  struct stat st {};
  Stamp now;
  if (::stat(path_.c_str(), &st) == 0)
    now = Stamp{st.st_ino, st.st_size, int64_t(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec,
                int64_t(st.st_ctim.tv_sec) * 1'000'000'000 + st.st_ctim.tv_nsec};
  if (now == stamp_ && stamp_.inode != 0) return state_;
  stamp_ = now;
  auto loaded = loadTokensFile(path_);
  if (loaded.ok()) {
    entries_ = std::move(*loaded);
    state_ = OkStatus();
  } else {
    entries_.clear();
    state_ = loaded.status();
  }
  return state_;
}

StatusOr<std::optional<TokenEntry>> TokenStore::lookup(std::string_view token) {
  std::lock_guard lock(mutex_);
  MVHSI_RETURN_IF_ERROR(refresh());
  return matchToken(entries_, token);
}

size_t TokenStore::size() {
  std::lock_guard lock(mutex_);
  (void)refresh();
  return entries_.size();
}

}  // namespace mvhsi::daemon
