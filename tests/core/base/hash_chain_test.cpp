// SPDX-License-Identifier: Apache-2.0
#include "core/base/hash_chain.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/base/sha256.h"

namespace mvhsi {
namespace {

using ::testing::HasSubstr;

// Five chained records, as lines.
std::vector<std::string> chain(int n = 5) {
  std::vector<std::string> lines;
  std::string prev(kChainGenesis);
  for (int i = 1; i <= n; ++i) {
    const std::string record = fmt::format(R"({{"seq":{},"rpc":"/mvhsi.v1.Captures/StartCapture"}})", i);
    auto line = chainLine(prev, record);
    EXPECT_TRUE(line.ok());
    lines.push_back(*line);
    prev = chainHash(prev, record);
  }
  return lines;
}

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l;
  return s;
}

std::vector<size_t> brokenLines(const ChainReport& r) {
  std::vector<size_t> out;
  for (const auto& b : r.breaks) out.push_back(b.line);
  return out;
}

TEST(HashChain, LinkIsSha256OfPreviousHashAndRecord) {
  EXPECT_EQ(chainHash(kChainGenesis, "x"), sha256Hex(std::string(kChainGenesis) + "\nx"));
  auto line = chainLine(kChainGenesis, "x");
  ASSERT_TRUE(line.ok());
  EXPECT_EQ(*line, "x\t" + chainHash(kChainGenesis, "x") + "\n");
}

TEST(HashChain, IntactChainVerifiesAndReportsItsHead) {
  const auto lines = chain();
  const ChainReport r = verifyChain(join(lines));
  EXPECT_TRUE(r.intact());
  EXPECT_EQ(r.lines, 5u);
  EXPECT_EQ(r.head, lines.back().substr(lines.back().find('\t') + 1, 64));
  EXPECT_EQ(r.records.front(), R"({"seq":1,"rpc":"/mvhsi.v1.Captures/StartCapture"})");
  EXPECT_EQ(verifyChain("").head, kChainGenesis);
}

TEST(HashChain, EditedLineIsTheOneReported) {
  auto lines = chain();
  lines[2].replace(lines[2].find("StartCapture"), 12, "DeleteCapture");
  const ChainReport r = verifyChain(join(lines));
  EXPECT_EQ(brokenLines(r), std::vector<size_t>{3});
  EXPECT_THAT(r.breaks[0].what, HasSubstr("edited"));
}

TEST(HashChain, EditedLastLineIsDetected) {
  auto lines = chain();
  lines[4].replace(lines[4].find("\"seq\":5"), 7, "\"seq\":9");
  EXPECT_EQ(brokenLines(verifyChain(join(lines))), std::vector<size_t>{5});
}

TEST(HashChain, RemovedLineBreaksTheLineAfterTheGap) {
  auto lines = chain();
  lines.erase(lines.begin() + 1);
  EXPECT_EQ(brokenLines(verifyChain(join(lines))), std::vector<size_t>{2});
  lines = chain();
  lines.erase(lines.begin());
  EXPECT_EQ(brokenLines(verifyChain(join(lines))), std::vector<size_t>{1});
}

TEST(HashChain, SwappedLinesBreakBothAndTheNext) {
  auto lines = chain();
  std::swap(lines[1], lines[2]);
  // Line 4 was chained to the record now on line 2.
  EXPECT_EQ(brokenLines(verifyChain(join(lines))), (std::vector<size_t>{2, 3, 4}));
}

TEST(HashChain, RechainedEditIsCaughtOnlyByTheHead) {
  // Whoever rewrites every hash after an edit produces a valid chain; only an earlier copy of the head
  // tells. This is why mvhsid logs the head to the journal.
  const auto original = chain();
  const ChainReport before = verifyChain(join(original));
  std::vector<std::string> forged;
  std::string prev(kChainGenesis);
  for (const auto& r : before.records) {
    std::string record = r;
    if (record.find("\"seq\":2") != std::string::npos) record.replace(record.find("Start"), 5, "Abort");
    forged.push_back(*chainLine(prev, record));
    prev = chainHash(prev, record);
  }
  const ChainReport after = verifyChain(join(forged));
  EXPECT_TRUE(after.intact());
  EXPECT_NE(after.head, before.head);
}

TEST(HashChain, TornLastLineAndMissingHashAreBreaks) {
  auto lines = chain(3);
  std::string text = join(lines);
  text.resize(text.size() - 10);
  ChainReport r = verifyChain(text);
  EXPECT_EQ(brokenLines(r), std::vector<size_t>{3});
  EXPECT_THAT(r.breaks[0].what, HasSubstr("cut short"));

  r = verifyChain(join(chain(2)) + "not a chained line\n");
  EXPECT_EQ(brokenLines(r), std::vector<size_t>{3});
  EXPECT_THAT(r.breaks[0].what, HasSubstr("no hash"));
}

TEST(HashChain, RecordsWithLineBreaksOrTabsAreRefused) {
  EXPECT_FALSE(chainLine(kChainGenesis, "a\nb").ok());
  EXPECT_FALSE(chainLine(kChainGenesis, "a\tb").ok());
  EXPECT_FALSE(chainLine(kChainGenesis, "a\rb").ok());
}

}  // namespace
}  // namespace mvhsi
