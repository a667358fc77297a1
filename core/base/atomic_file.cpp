// SPDX-License-Identifier: Apache-2.0
#include "core/base/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace mvhsi {
namespace {

namespace fs = std::filesystem;

Status errnoStatus(int err, std::string_view what, const fs::path& path) {
  const std::string msg = fmt::format("{} {}: {}", what, path.string(), std::strerror(err));
  switch (err) {
    case ENOENT:
      return absl::NotFoundError(msg);
    case EACCES:
    case EPERM:
    case EROFS:
      return absl::PermissionDeniedError(msg);
    case ENOSPC:
    case EDQUOT:
      return absl::ResourceExhaustedError(msg + " (free disk space on the data volume)");
    case EFBIG:  // beyond the process's file size limit (ulimit -f) or the file system's largest file
      return absl::ResourceExhaustedError(msg +
                                          " (raise the file size limit, ulimit -f, or use another volume)");
    default:
      return absl::InternalError(msg);
  }
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

StatusOr<fs::path> makeTemporary(const fs::path& path, int* fd_out, unsigned mode = 0644) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::string templ = (dir / ("." + path.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(templ.data());
  if (fd < 0) return errnoStatus(errno, "cannot create a temporary file beside", path);
  ::fchmod(fd, static_cast<mode_t>(mode));
  *fd_out = fd;
  return fs::path(templ);
}

Status commit(const fs::path& tmp, const fs::path& path) {
  MVHSI_RETURN_IF_ERROR(fsyncFile(tmp));
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return errnoStatus(err, "cannot rename temporary onto", path);
  }
  return fsyncDirectory(path.has_parent_path() ? path.parent_path() : fs::path("."));
}

}  // namespace

Status fsyncFile(const fs::path& path) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return errnoStatus(errno, "cannot open for fsync", path);
  if (::fsync(fd.get()) != 0) return errnoStatus(errno, "fsync failed for", path);
  return OkStatus();
}

Status fsyncDirectory(const fs::path& dir) {
  Fd fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) return errnoStatus(errno, "cannot open directory", dir);
  if (::fsync(fd.get()) != 0) return errnoStatus(errno, "fsync failed for directory", dir);
  return OkStatus();
}

Status writeFileAtomic(const fs::path& path, std::string_view data, unsigned mode) {
  int raw_fd = -1;
  MVHSI_ASSIGN_OR_RETURN(const fs::path tmp, makeTemporary(path, &raw_fd, mode));
  {
    Fd fd(raw_fd);
    const char* p = data.data();
    size_t left = data.size();
    while (left > 0) {
      const ssize_t n = ::write(fd.get(), p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::unlink(tmp.c_str());
        return errnoStatus(err, "cannot write", path);
      }
      p += n;
      left -= static_cast<size_t>(n);
    }
    if (::fsync(fd.get()) != 0) {
      const int err = errno;
      ::unlink(tmp.c_str());
      return errnoStatus(err, "fsync failed for", path);
    }
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return errnoStatus(err, "cannot rename temporary onto", path);
  }
  return fsyncDirectory(path.has_parent_path() ? path.parent_path() : fs::path("."));
}

Status writeFileAtomicWith(const fs::path& path, const std::function<Status(const fs::path& tmp)>& writer) {
  int raw_fd = -1;
  MVHSI_ASSIGN_OR_RETURN(const fs::path tmp, makeTemporary(path, &raw_fd));
  ::close(raw_fd);
  Status st = writer(tmp);
  if (!st.ok()) {
    std::error_code ec;
    fs::remove(tmp, ec);
    return st;
  }
  return commit(tmp, path);
}

StatusOr<std::string> readFile(const fs::path& path) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return errnoStatus(errno, "cannot open", path);
  std::string out;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd.get(), buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errnoStatus(errno, "cannot read", path);
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  return out;
}

bool isAtomicWriteTemporary(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.size() > 12 && name.front() == '.' && name.rfind(".tmp-") == name.size() - 11;
}

}  // namespace mvhsi
