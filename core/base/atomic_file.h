// SPDX-License-Identifier: Apache-2.0
// Crash-safe file writes. A reader (or a restart after a crash) sees either no file / the old file, or the
// complete new one, never a torn one: write a temporary in the same directory, fsync it, rename it over the
// target, fsync the directory.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

#include "core/base/status.h"

namespace mvhsi {

// Writes `data` to `path` atomically and durably, with permissions `mode` (from the start: a private file is
// never readable by others, not even as the temporary).
Status writeFileAtomic(const std::filesystem::path& path, std::string_view data, unsigned mode = 0644);

// For libraries that insist on writing to a file name themselves (libtiff, OpenCV, SQLite backups):
// `writer` is handed a temporary path in the target directory; when it returns OK the temporary is fsynced
// and renamed onto `path`. On error the temporary is removed and `path` is untouched.
Status writeFileAtomicWith(const std::filesystem::path& path,
                           const std::function<Status(const std::filesystem::path& tmp)>& writer);

// fsync a directory, making earlier renames/creates in it durable.
Status fsyncDirectory(const std::filesystem::path& dir);

// fsync an existing file by path.
Status fsyncFile(const std::filesystem::path& path);

// Reads a whole file; NotFound / PermissionDenied / DataLoss errors name the path.
StatusOr<std::string> readFile(const std::filesystem::path& path);

// True for names this module uses for its temporaries (".<name>.tmp-XXXXXX"); storage reconciliation
// deletes such leftovers of a crash.
bool isAtomicWriteTemporary(const std::filesystem::path& path);

}  // namespace mvhsi
