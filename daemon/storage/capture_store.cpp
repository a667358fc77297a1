// SPDX-License-Identifier: Apache-2.0
#include "daemon/storage/capture_store.h"

#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <ctime>
#include <random>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/capture/processed_files.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

std::string makeCaptureId(Clock::WallTime start) {
  const std::string iso = formatUtc(start);  // 2026-12-14T17:11:20.123Z
  std::string compact;
  for (char c : iso.substr(0, 19))
    if (c != '-' && c != ':') compact += c;
  std::random_device rd;
  return fmt::format("{}Z-{:06x}", compact, rd() & 0xFFFFFF);
}

bool isValidCaptureId(const std::string& id) {
  // YYYYMMDDTHHMMSSZ-xxxxxx
  if (id.size() != 23 || id[8] != 'T' || id[15] != 'Z' || id[16] != '-') return false;
  for (int i = 0; i < 23; ++i) {
    if (i == 8 || i == 15 || i == 16) continue;
    const char c = id[i];
    if (i < 15 ? !(c >= '0' && c <= '9') : !((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

std::optional<Clock::WallTime> captureIdTime(const std::string& id) {
  if (!isValidCaptureId(id)) return std::nullopt;
  std::tm tm{};
  tm.tm_year = std::stoi(id.substr(0, 4)) - 1900;
  tm.tm_mon = std::stoi(id.substr(4, 2)) - 1;
  tm.tm_mday = std::stoi(id.substr(6, 2));
  tm.tm_hour = std::stoi(id.substr(9, 2));
  tm.tm_min = std::stoi(id.substr(11, 2));
  tm.tm_sec = std::stoi(id.substr(13, 2));
  return std::chrono::system_clock::from_time_t(::timegm(&tm));
}

std::string nextCaptureId(Clock::WallTime start, const std::string& newest) {
  const auto after = captureIdTime(newest);
  if (after && start < *after + std::chrono::seconds(1)) start = *after + std::chrono::seconds(1);
  return makeCaptureId(start);
}

CaptureStore::CaptureStore(fs::path root, StorageHooks hooks)
    : root_(std::move(root)), hooks_(std::move(hooks)) {}

Status CaptureStore::init() {
  std::error_code ec;
  fs::create_directories(capturesDir(), ec);
  if (ec)
    return absl::PermissionDeniedError(
        fmt::format("data root {}: cannot create {} ({}); check --data and its permissions", root_.string(),
                    capturesDir().string(), ec.message()));
  return OkStatus();
}

StatusOr<uint64_t> CaptureStore::freeBytes() const {
  if (hooks_.free_bytes) return hooks_.free_bytes(root_);
  struct statvfs st {};
  if (::statvfs(root_.c_str(), &st) != 0)
    return absl::InternalError(
        fmt::format("data root {}: statvfs failed: {}", root_.string(), std::strerror(errno)));
  return uint64_t(st.f_bavail) * uint64_t(st.f_frsize);
}

Status CaptureStore::checkFreeSpace(uint64_t needed, uint64_t reserve) const {
  MVHSI_ASSIGN_OR_RETURN(uint64_t free, freeBytes());
  if (free < needed + reserve) {
    auto mb = [](uint64_t b) { return double(b) / (1024.0 * 1024.0); };
    return absl::ResourceExhaustedError(
        fmt::format("data root {}: {:.1f} MiB free, but this capture needs {:.1f} MiB plus the {:.0f} MiB "
                    "reserve; free disk "
                    "space (delete or move old captures) or start mvhsid with --data on a larger volume",
                    root_.string(), mb(free), mb(needed), mb(reserve)));
  }
  return OkStatus();
}

Status CaptureStore::createCapture(const std::string& id) {
  const fs::path dir = captureDir(id);
  std::error_code ec;
  if (fs::exists(dir, ec))
    return absl::AlreadyExistsError(fmt::format("capture directory {} already exists", dir.string()));
  if (!fs::create_directory(dir, ec) || ec)
    return absl::PermissionDeniedError(
        fmt::format("cannot create capture directory {}: {}", dir.string(), ec.message()));
  return fsyncDirectory(capturesDir());
}

Status CaptureStore::writeFile(const fs::path& path, std::string_view bytes) {
  if (hooks_.before_write) MVHSI_RETURN_IF_ERROR(hooks_.before_write(path, bytes.size()));
  std::error_code ec;
  if (!fs::exists(path.parent_path(), ec)) {
    fs::create_directories(path.parent_path(), ec);
    if (ec)
      return absl::PermissionDeniedError(
          fmt::format("cannot create {}: {}", path.parent_path().string(), ec.message()));
    MVHSI_RETURN_IF_ERROR(fsyncDirectory(path.parent_path().parent_path()));
  }
  return writeFileAtomic(path, bytes);
}

StatusOr<FileEntry> CaptureStore::writeTiff(const std::string& id, const std::string& rel,
                                            const cv::Mat& image, const std::string& role,
                                            const io::TiffTags& tags) {
  const int type = image.type();
  if (type != CV_16UC1 && type != CV_8UC3 && type != CV_16UC3)
    return absl::InvalidArgumentError(fmt::format(
        "capture {}: {}: unsupported frame type {} (need 16-bit mono or 8/16-bit RGB)", id, rel, type));
  auto encoded = io::encodeTiff(image, io::frameTiffOptions(image, tags));
  if (!encoded.ok()) return annotate(encoded.status(), fmt::format("capture {}: {}", id, rel));
  const std::string& bytes = *encoded;
  const fs::path path = captureDir(id) / rel;
  Status st = writeFile(path, bytes);
  if (!st.ok()) return annotate(st, fmt::format("capture {}: writing {}", id, rel));
  ::chmod(path.c_str(), 0444);  // raw data is never modified after it is written
  FileEntry e;
  e.path = rel;
  e.sha256 = sha256Hex(bytes);
  e.bytes = bytes.size();
  e.role = role;
  return e;
}

namespace {

// temp → write → fsync → rename, like writeFileAtomic but without the directory fsync. The temporary uses the
// same ".name.tmp-XXXXXX" naming, so reconciliation removes a leftover.
Status replaceFile(const fs::path& path, std::string_view bytes) {
  std::string templ = (path.parent_path() / ("." + path.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(templ.data());
  if (fd < 0)
    return absl::InternalError(
        fmt::format("cannot create a temporary beside {}: {}", path.string(), std::strerror(errno)));
  ::fchmod(fd, 0644);
  const char* p = bytes.data();
  size_t left = bytes.size();
  int err = 0;
  while (left > 0 && !err) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno != EINTR) err = errno;
    if (n > 0) {
      p += n;
      left -= size_t(n);
    }
  }
  if (!err && ::fsync(fd) != 0) err = errno;
  ::close(fd);
  if (!err && ::rename(templ.c_str(), path.c_str()) != 0) err = errno;
  if (err) {
    ::unlink(templ.c_str());
    const std::string msg = fmt::format("cannot write {}: {}", path.string(), std::strerror(err));
    if (err == EFBIG)  // as writeFileAtomic: past the file size limit (ulimit -f)
      return absl::ResourceExhaustedError(msg +
                                          " (raise the file size limit, ulimit -f, or use another volume)");
    return err == ENOSPC || err == EDQUOT
               ? absl::ResourceExhaustedError(msg + " (free disk space on the data volume)")
               : absl::InternalError(msg);
  }
  return OkStatus();
}

}  // namespace

Status CaptureStore::writeManifest(const Manifest& manifest, bool durable) {
  const fs::path path = captureDir(manifest.capture_id) / "manifest.json";
  const std::string text = manifest.dump();
  Status st;
  if (durable) {
    st = writeFile(path, text);
  } else {
    if (hooks_.before_write) st = hooks_.before_write(path, text.size());
    if (st.ok()) st = replaceFile(path, text);
  }
  return annotate(st, fmt::format("capture {}: writing manifest.json", manifest.capture_id));
}

StatusOr<Manifest> CaptureStore::readManifest(const std::string& id) const {
  auto m = capture::readManifest(captureDir(id), absl::StatusCode::kDataLoss);
  if (!m.ok() && m.status().code() != absl::StatusCode::kNotFound)
    return annotate(m.status(), fmt::format("capture {}", id));
  return m;
}

std::vector<FileEntry> CaptureStore::processedFiles(const std::string& id) const {
  const fs::path processed = captureDir(id) / "processed";
  std::error_code ec;
  if (!fs::is_directory(processed, ec)) return {};
  auto index = capture::readProcessedFiles(processed);
  if (!index.ok()) index = capture::indexProcessedFiles(processed);
  if (!index.ok()) return {};
  std::vector<FileEntry> out;
  for (FileEntry& f : index->files) {
    if (!fs::exists(processed / f.path, ec)) continue;  // removed by hand since
    f.path = (fs::path("processed") / f.path).string();
    out.push_back(std::move(f));
  }
  return out;
}

StatusOr<bool> CaptureStore::indexProcessed(const std::string& id) {
  const fs::path processed = captureDir(id) / "processed";
  std::error_code ec;
  if (!fs::is_directory(processed, ec) || fs::exists(processed / capture::kProcessedFilesFile, ec))
    return false;
  MVHSI_ASSIGN_OR_RETURN(capture::ProcessedFiles index, capture::indexProcessedFiles(processed));
  MVHSI_RETURN_IF_ERROR(writeFile(processed / capture::kProcessedFilesFile, index.dump()));
  return true;
}

std::vector<std::string> CaptureStore::listCaptures() const {
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(capturesDir(), ec)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() && isValidCaptureId(name)) ids.push_back(name);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

Status CaptureStore::deleteCapture(const std::string& id) {
  if (!isValidCaptureId(id)) return absl::InvalidArgumentError(fmt::format("'{}' is not a capture id", id));
  const fs::path dir = captureDir(id);
  const fs::path doomed = capturesDir() / (".deleting-" + id);
  std::error_code ec;
  if (!fs::exists(dir, ec))
    return absl::NotFoundError(fmt::format("no capture {} under {}", id, capturesDir().string()));
  fs::rename(dir, doomed, ec);
  if (ec) return absl::PermissionDeniedError(fmt::format("cannot remove capture {}: {}", id, ec.message()));
  MVHSI_RETURN_IF_ERROR(fsyncDirectory(capturesDir()));
  fs::remove_all(doomed, ec);  // a leftover .deleting-* is finished at the next start-up
  if (ec)
    return absl::InternalError(
        fmt::format("capture {} is gone but {} could not be removed: {}", id, doomed.string(), ec.message()));
  return OkStatus();
}

}  // namespace mvhsi::daemon
