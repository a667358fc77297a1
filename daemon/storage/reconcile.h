// SPDX-License-Identifier: Apache-2.0
// Start-up reconciliation of the catalogue with the capture directories (docs/storage.md):
//  - leftovers of interrupted atomic writes (.name.tmp-XXXXXX) and of deletions (.deleting-<id>) are removed;
//  - a capture whose manifest still says in_progress was interrupted (crash, power loss, kill -9): it becomes
//    "incomplete", every listed file is verified against its SHA-256 (missing/changed → marked corrupt and
//    named in the error), complete frames the manifest did not list yet go to recovered_files;
//  - every capture's catalogue row is rewritten from its manifest (the truth); rows without a directory are
//    dropped; processing that was running is marked interrupted;
//  - a processed/ without files.json (written by an older daemon) gets one: its files hashed once.
#pragma once

#include <string>
#include <vector>

#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::daemon {

struct ReconcileReport {
  int captures = 0;
  std::vector<std::string> interrupted;    // marked incomplete now
  std::vector<std::string> corrupt_files;  // "id/path: why"
  int temporaries_removed = 0;
  int recovered_files = 0;
  std::vector<std::string> rows_removed;  // catalogue rows without a directory
  std::vector<std::string> unreadable;    // directories whose manifest could not be read ("id: why")
  int processed_indexed = 0;              // processed/ directories given their files.json now
};

StatusOr<ReconcileReport> reconcile(CaptureStore& store, Catalogue& catalogue, const std::string& now_utc);

}  // namespace mvhsi::daemon
