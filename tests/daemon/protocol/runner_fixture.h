// SPDX-License-Identifier: Apache-2.0
// The runner on a fake rig and a virtual clock, with helpers to start a run, wait for its end and pick its
// documents apart.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include "daemon/protocol/protocol_library.h"
#include "tests/daemon/protocol/fake_run_rig.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon::protocol::testing {

using nlohmann::json;

class RunnerTest : public daemon::testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    store_ = std::make_unique<RunStore>(dir_);
    ASSERT_TRUE(store_->init().ok());
    rig_ = std::make_unique<FakeRunRig>(clock_);
    auto log =
        std::make_shared<spdlog::logger>("runner-test", std::make_shared<spdlog::sinks::null_sink_mt>());
    runner_ = std::make_unique<ProtocolRunner>(*rig_, *store_, clock_, RunnerOptions{}, log);
  }
  void TearDown() override {
    runner_.reset();
    TempDirTest::TearDown();
  }

  StatusOr<std::string> start(const std::string& protocol_name, bool ack_all = true) {
    auto p = shippedProtocol(protocol_name);
    if (!p.ok()) return p.status();
    return start(std::move(*p), ack_all);
  }
  StatusOr<std::string> start(Protocol p, bool ack_all = true) {
    StartRequest r;
    r.protocol = std::move(p);
    r.subject_id = "P-0001";
    r.session_id = "S-1";
    r.operator_name = "tester";
    r.ack_all = ack_all;
    return runner_->start(std::move(r));
  }
  static Protocol parse(const std::string& text) {
    auto p = parseProtocol(text, "test.yaml");
    EXPECT_TRUE(p.ok()) << p.status();
    return p.ok() ? *p : Protocol{};
  }

  // The run's documents once its stop document is on disk.
  std::vector<Document> finished(const std::string& id) {
    std::vector<Document> docs;
    EXPECT_TRUE(eventually([&] {
      auto d = store_->read(id);
      if (!d.ok() || d->empty() || d->back().name != doc::kStop) return false;
      docs = *d;
      return true;
    })) << "run "
        << id << " did not end";
    EXPECT_TRUE(eventually([&] { return runner_->activeRunId().empty(); }));
    return docs;
  }
  RunState state(const std::string& id) const {
    auto s = runner_->status(id);
    return s ? s->state : RunState::Failed;
  }
  bool waitForState(const std::string& id, RunState st) {
    return eventually([&] { return state(id) == st; });
  }
  bool waitForPrompt(const std::string& id, const std::string& stage) {
    return eventually([&] {
      auto s = runner_->status(id);
      return s && s->prompt && s->prompt->stage == stage;
    });
  }

  static std::vector<Document> named(const std::vector<Document>& docs, const std::string& name) {
    std::vector<Document> out;
    for (const Document& d : docs)
      if (d.name == name) out.push_back(d);
    return out;
  }
  // Stage time of each event of `stage`.
  static std::vector<double> stageTimes(const std::vector<Document>& docs, const std::string& stage) {
    std::vector<double> t;
    for (const Document& d : named(docs, doc::kEvent))
      if (d.body["stage"] == stage) t.push_back(d.body["stage_time_s"].get<double>());
    return t;
  }
  static json stageEnd(const std::vector<Document>& docs, const std::string& stage) {
    for (const Document& d : named(docs, doc::kStage))
      if (d.body["stage"] == stage && d.body["phase"] == "end") return d.body;
    return json();
  }
  static json interruption(const std::vector<Document>& docs, const std::string& kind) {
    for (const Document& d : named(docs, doc::kInterruption))
      if (d.body["kind"] == kind) return d.body;
    return json();
  }

  VirtualClock clock_;
  std::unique_ptr<RunStore> store_;
  std::unique_ptr<FakeRunRig> rig_;
  std::unique_ptr<ProtocolRunner> runner_;
};

// Virtual time always lands on exact values; comparisons allow float round-off only.
MATCHER_P(NearSeconds, expected, "") { return std::abs(arg - expected) < 1e-6; }

}  // namespace mvhsi::daemon::protocol::testing
