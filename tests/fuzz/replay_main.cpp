// SPDX-License-Identifier: Apache-2.0
// The replay driver of the ordinary (g++) build: feeds every file of the given corpus directories (or files)
// to the target's LLVMFuzzerTestOneInput once, so that each CI run re-checks the seeds and every crash that
// fuzzing once found. With `--mutations N` it then feeds N mutants of the corpus (tests/fuzz/mutator.h, a
// fixed seed: the same inputs in every run), a bounded fuzz run that needs no clang. A crash, sanitizer
// report or hang fails the ctest case; a parser error is expected. The input being tried is written to
// `--last-input FILE` first, so that a crash leaves it behind to reproduce.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

#include "tests/fuzz/fuzz_support.h"
#include "tests/fuzz/mutator.h"

namespace {

struct Options {
  std::vector<std::filesystem::path> corpora;
  size_t mutations = 0;
  uint64_t seed = 1;
  std::filesystem::path last_input;
};

bool parseOptions(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--mutations" && has_value) {
      o->mutations = std::strtoull(argv[++i], nullptr, 10);
    } else if (arg == "--seed" && has_value) {
      o->seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (arg == "--last-input" && has_value) {
      o->last_input = argv[++i];
    } else if (arg.rfind("--", 0) == 0) {
      std::fprintf(stderr, "%s: unknown option %s\n", argv[0], arg.c_str());
      return false;
    } else if (!std::filesystem::exists(arg)) {
      std::fprintf(stderr, "%s: no such corpus: %s\n", argv[0], arg.c_str());
      return false;
    } else {
      o->corpora.push_back(arg);
    }
  }
  if (o->corpora.empty()) {
    std::fprintf(stderr, "usage: %s [--mutations N] [--seed S] [--last-input FILE] CORPUS_DIR_OR_FILE...\n",
                 argv[0]);
    return false;
  }
  return true;
}

void run(const std::string& bytes, const Options& o) {
  if (!o.last_input.empty()) {
    std::error_code ec;
    std::filesystem::remove(o.last_input,
                            ec);  // not a truncation: ext4 flushes those on close (fuzz_support)
    std::ofstream(o.last_input, std::ios::binary) << bytes;
  }
  LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parseOptions(argc, argv, &o)) return 2;
  std::vector<std::string> inputs;
  for (const auto& corpus : o.corpora) {
    for (const auto& file : mvhsi::fuzz::corpusFiles(corpus)) {
      std::ifstream in(file, std::ios::binary);
      inputs.emplace_back((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      std::fprintf(stderr, "replaying %s (%zu bytes)\n", file.c_str(), inputs.back().size());
      run(inputs.back(), o);
    }
  }
  if (inputs.empty()) {
    std::fprintf(stderr, "%s: the corpus is empty\n", argv[0]);
    return 1;  // an empty corpus would make the test pass without testing anything
  }
  std::printf("replayed %zu inputs\n", inputs.size());
  if (o.mutations == 0) return 0;
  mvhsi::fuzz::Mutator mutator(o.seed);
  for (size_t i = 0; i < o.mutations; ++i) {
    const std::string& base = inputs[i % inputs.size()];
    const std::string& other = inputs[(i * 7 + 3) % inputs.size()];
    run(mutator.mutate(base, other), o);
  }
  std::printf("ran %zu mutants (seed %llu)\n", o.mutations, static_cast<unsigned long long>(o.seed));
  return 0;
}
