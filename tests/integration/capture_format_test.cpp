// SPDX-License-Identifier: Apache-2.0
// The capture format across versions, end to end with the real mvhsid, mvhsictl and `mvhsi fuse`: captures
// written by 0.1.0 (tests/fixtures/captures-v0.1.0) still list, download, reprocess to the same results;
// captures taken now on the simulated rig, their results and processed-file index validate against the JSON
// Schemas in docs/schema/.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/tiff.h"
#include "tests/integration/processes.h"

namespace mvhsi::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

const fs::path kSource = MVHSI_TEST_SOURCE_DIR;
const fs::path kFixture = kSource / "tests/fixtures/captures-v0.1.0";
const fs::path kFixtureRig = kSource / "tests/fixtures/capture-rig.yaml";
const std::string kReference = "20261224T094916Z-8fd6ed";
const std::string kSubject = "20261224T094919Z-02aedb";

class CaptureFormatTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = freshTestDir("mvhsi-format-");
    data_ = dir_ / "data";
  }
  void TearDown() override {
    daemon_.reset();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  // mvhsid on the fixture's small simulated rig, processing with this build's `mvhsi fuse`.
  void startDaemon() {
    Daemon d = startMvhsid(MVHSID_PATH, kFixtureRig, data_, dir_);
    daemon_ = std::move(d.process);
    ASSERT_FALSE(d.server.empty()) << daemon_->err();
    server_ = d.server;
  }
  Result mvhsictl(std::vector<std::string> args, std::chrono::seconds timeout = std::chrono::seconds(60)) {
    args.insert(args.begin(), {MVHSICTL_PATH, "--server", server_, "--timeout", "20"});
    return run(args, dir_, timeout);
  }
  json showJson(const std::string& id) {
    Result r = mvhsictl({"--json", "show", id});
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out.empty() ? "{}" : r.out);
  }
  // Every file `show` lists has, on disk, the size and SHA-256 it lists; returns path → sha256.
  std::map<std::string, std::string> verifyListedFiles(const std::string& id) {
    std::map<std::string, std::string> files;
    const json shown = showJson(id);
    for (const auto& f : shown["files"]) {
      const std::string path = f["path"];
      const fs::path on_disk = data_ / "captures" / id / path;
      EXPECT_EQ(sha256File(on_disk).value_or("missing"), f["sha256"].get<std::string>()) << path;
      EXPECT_EQ(std::to_string(fs::file_size(on_disk)), f.value("bytes", std::string("0"))) << path;
      files[path] = f["sha256"];
    }
    return files;
  }
  // The schema validator (python3-jsonschema) over every capture file below `root`.
  Result validate(const fs::path& root) {
    return run({"/usr/bin/python3", (kSource / "tests/core/capture/validate_capture_files.py").string(),
                (kSource / "docs/schema").string(), root.string()},
               dir_);
  }

  fs::path dir_, data_;
  std::string server_;
  std::unique_ptr<Process> daemon_;
};

TEST_F(CaptureFormatTest, CapturesWrittenByTheFirstVersionListDownloadAndReprocessToTheSameResults) {
  fs::copy(kFixture, data_, fs::copy_options::recursive);
  const json before = json::parse(*readFile(data_ / "captures" / kSubject / "processed/results.json"));
  startDaemon();

  Result list = mvhsictl({"--json", "list"});
  ASSERT_EQ(list.code, 0) << list.err;
  ASSERT_EQ(json::parse(list.out)["captures"].size(), 2u);
  const json subject = showJson(kSubject);
  EXPECT_EQ(subject["summary"]["state"], "complete");
  EXPECT_EQ(subject["summary"]["references_from"], kReference);

  // The raw frames as the manifest lists them, the processed files as 0.1.0 wrote them: all listed, all
  // with their real checksums, all downloaded and verified.
  const auto listed = verifyListedFiles(kSubject);
  EXPECT_EQ(listed.size(), 6u + 7u);  // DSLR + 5 bands; 5 oximetry outputs, results.json, processing.log
  EXPECT_EQ(listed.count("processed/results.json"), 1u);
  EXPECT_EQ(listed.count("processed/processing.log"), 1u);
  Result fetch = mvhsictl({"fetch", kSubject, (dir_ / "fetched").string()});
  EXPECT_EQ(fetch.code, 0) << fetch.err;
  EXPECT_THAT(fetch.out, HasSubstr("all checksums verified"));
  EXPECT_EQ(verifyListedFiles(kReference).size(), 10u);

  // Processed again by this version: every figure 0.1.0 reported is the same, and every file it wrote is
  // there with its role (but the residual map, a diagnostic now written only with `--keep diagnostics`),
  // TIFFs now compressed and decoding to the samples 0.1.0 wrote: integer maps bit for bit, float maps
  // within the 12 kept mantissa bits (2^-13 of each value; NaN stays NaN). The PNG preview is drawn anew
  // (viridis, tissue mask, colour bar). Added since: the tissue mask and the regularised map.
  Result process = mvhsictl({"process", kSubject}, std::chrono::seconds(120));
  ASSERT_EQ(process.code, 0) << process.err;
  const json after = json::parse(*readFile(data_ / "captures" / kSubject / "processed/results.json"));
  for (const auto& [key, value] : before["oximetry"].items()) EXPECT_EQ(after["oximetry"][key], value) << key;
  std::map<std::string, json> now_files;
  for (const json& f : after["files"]) now_files[f["path"]] = f;
  for (const json& then : before["files"]) {
    const std::string rel = then["path"];
    if (rel == "oximetry_residual.tif") {
      EXPECT_EQ(now_files.count(rel), 0u) << "diagnostics are not kept by default";
      continue;
    }
    ASSERT_EQ(now_files.count(rel), 1u) << rel << " is no longer written";
    const json now = now_files[rel];
    now_files.erase(rel);
    EXPECT_EQ(now["role"], then["role"]);
    if (fs::path(rel).extension() != ".tif") continue;
    EXPECT_LT(now["bytes"].get<uint64_t>(), then["bytes"].get<uint64_t>()) << rel;
    auto old_map = io::readTiff(kFixture / "captures" / kSubject / "processed" / rel);
    auto new_map = io::readTiff(data_ / "captures" / kSubject / "processed" / rel);
    ASSERT_TRUE(old_map.ok() && new_map.ok()) << rel;
    ASSERT_EQ(old_map->size(), new_map->size()) << rel;
    ASSERT_EQ(old_map->type(), new_map->type()) << rel;
    if (old_map->depth() == CV_32F) {
      for (int y = 0; y < old_map->rows; ++y)
        for (int x = 0; x < old_map->cols; ++x) {
          const float then_v = old_map->at<float>(y, x), now_v = new_map->at<float>(y, x);
          if (std::isnan(then_v)) {
            ASSERT_TRUE(std::isnan(now_v)) << rel << " at " << x << "," << y;
          } else {
            ASSERT_LE(std::abs(double(now_v) - then_v), std::ldexp(std::abs(double(then_v)), -13))
                << rel << " at " << x << "," << y;
          }
        }
      continue;
    }
    for (int y = 0; y < old_map->rows; ++y)  // bit for bit
      ASSERT_EQ(std::memcmp(old_map->ptr(y), new_map->ptr(y), old_map->cols * old_map->elemSize()), 0) << rel;
  }
  std::vector<std::string> added;
  for (const auto& [path, f] : now_files) added.push_back(path);
  EXPECT_EQ(added, (std::vector<std::string>{"oximetry_mask.tif", "oximetry_sto2_regularised.tif"}));
  EXPECT_EQ(after["complete"], before["complete"]);
  verifyListedFiles(kSubject);

  Result valid = validate(data_);
  EXPECT_EQ(valid.code, 0) << valid.out << valid.err;
  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(std::chrono::seconds(10)), 0) << daemon_->err();
}

TEST_F(CaptureFormatTest, CapturesTakenNowValidateAgainstTheSchemas) {
  startDaemon();
  Result ref = mvhsictl({"capture", "--kind", "reference"});
  ASSERT_EQ(ref.code, 0) << ref.err;
  const std::string ref_id = ref.out.substr(0, ref.out.find('\n'));
  Result subj = mvhsictl({"capture", "--references", ref_id, "--wait"}, std::chrono::seconds(120));
  ASSERT_EQ(subj.code, 0) << subj.err;
  const std::string id = subj.out.substr(0, subj.out.find('\n'));
  ASSERT_TRUE(fs::exists(data_ / "captures" / id / "processed/results.json"));
  verifyListedFiles(id);

  Result valid = validate(data_);
  EXPECT_EQ(valid.code, 0) << valid.out << valid.err;
  EXPECT_THAT(valid.out, HasSubstr("valid mvhsi.capture/1"));
  EXPECT_THAT(valid.out, HasSubstr("valid mvhsi.results/1"));
  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(std::chrono::seconds(10)), 0) << daemon_->err();
}

}  // namespace
}  // namespace mvhsi::testing
