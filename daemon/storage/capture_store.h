// SPDX-License-Identifier: Apache-2.0
// The capture directories under a data root (docs/capture-format.md, docs/storage.md). Every file goes
// through writeFileAtomic (temp → fsync → rename → directory fsync): a file that exists is complete. Frames
// are made read-only once written, so a processing step cannot alter raw data by accident.
#pragma once

#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "core/capture/manifest.h"
#include "core/io/tiff.h"

namespace mvhsi::daemon {

// The capture format (core/capture) under the names the daemon uses.
using capture::BandEntry;
using capture::CaptureKind;
using capture::CaptureState;
using capture::DeviceRecord;
using capture::DslrEntry;
using capture::FileEntry;
using capture::formatUtc;
using capture::Manifest;
using capture::ProcessingState;

// Seams for tests and fault injection: a full disk, a crash mid-write.
struct StorageHooks {
  // Called before every file write with the final path and size. A non-OK status is returned instead of
  // writing (e.g. ResourceExhausted to simulate a full disk).
  std::function<Status(const std::filesystem::path& path, uint64_t bytes)> before_write{};
  // Free bytes on the volume of `path`; default statvfs (f_bavail × f_frsize).
  std::function<StatusOr<uint64_t>(const std::filesystem::path& path)> free_bytes{};
};

// "20261214T171120Z-3f9a0c": UTC start time plus 6 random hex digits.
std::string makeCaptureId(Clock::WallTime start);
bool isValidCaptureId(const std::string& id);
// The UTC start time (whole seconds) a valid capture id carries; nullopt for anything else.
std::optional<Clock::WallTime> captureIdTime(const std::string& id);
// The id for a capture starting at `start` that sorts after `newest` (the newest capture id there is, or
// empty): after the calendar clock was set back, the id's time is one second after the newest's instead, so
// the catalogue's order (by id) stays the order the captures were taken in. The manifest's started_at keeps
// the clock's own reading.
std::string nextCaptureId(Clock::WallTime start, const std::string& newest);

class CaptureStore {
 public:
  explicit CaptureStore(std::filesystem::path root, StorageHooks hooks = {});

  // Creates <root>/captures; PermissionDenied/… naming the path when it cannot.
  Status init();

  const std::filesystem::path& root() const { return root_; }
  std::filesystem::path capturesDir() const { return root_ / "captures"; }
  std::filesystem::path captureDir(const std::string& id) const { return capturesDir() / id; }
  std::filesystem::path cataloguePath() const { return root_ / "catalogue.sqlite"; }

  StatusOr<uint64_t> freeBytes() const;
  // ResourceExhausted when free space < needed + reserve, with both figures and what to do.
  Status checkFreeSpace(uint64_t needed_bytes, uint64_t reserve_bytes) const;

  // Creates the capture directory; AlreadyExists if it does.
  Status createCapture(const std::string& id);
  // Encodes (deflate TIFF with the horizontal predictor, strips of ~64 KiB, so any reader opens it), writes
  // atomically, checksums
  // and write-protects one frame; `rel` is relative to the capture dir. Frames are 16-bit mono (CCD) or
  // 8/16-bit colour (DSLR, B,G,R in memory); InvalidArgument for anything else.
  StatusOr<FileEntry> writeTiff(const std::string& id, const std::string& rel, const cv::Mat& image,
                                const std::string& role, const io::TiffTags& tags);
  // Any file, atomically (used by writeTiff and for manifests).
  Status writeFile(const std::filesystem::path& path, std::string_view bytes);
  // Atomic replace of manifest.json. `durable` also fsyncs the directory, so the new version survives a power
  // loss; without it a power loss may bring back the previous version (still complete and consistent: the
  // frames it lists were fsynced before it was written) — used for the per-step rewrites (docs/storage.md).
  Status writeManifest(const Manifest& manifest, bool durable = true);
  // NotFound when the capture or its manifest does not exist; DataLoss when the manifest is not JSON (it is
  // written atomically, so it was damaged); InvalidArgument naming the field for one that is not a manifest.
  StatusOr<Manifest> readManifest(const std::string& id) const;

  // The files of <capture>/processed with the sizes and checksums recorded when its processing completed
  // (processed/files.json); paths relative to the capture directory, sorted. A processed/ without that record
  // is indexed here, hashing what results.json does not give.
  std::vector<FileEntry> processedFiles(const std::string& id) const;
  // Writes processed/files.json for a processed/ that has none (one an older daemon wrote); false when there
  // was nothing to do.
  StatusOr<bool> indexProcessed(const std::string& id);

  // Capture ids (directory names that are valid ids), sorted.
  std::vector<std::string> listCaptures() const;
  // Removes a capture: renames it to .deleting-<id> (atomic: it is gone at once), then deletes the files.
  Status deleteCapture(const std::string& id);

 private:
  std::filesystem::path root_;
  StorageHooks hooks_;
};

}  // namespace mvhsi::daemon
