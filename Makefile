# The two README commands live here:  `make demo`  and  `make test`.
# Both install missing Debian packages first (needs root or sudo), then build with CMake + Ninja, warnings
# as errors (a plain `cmake` build leaves MVHSI_WERROR off).
SHELL      := /bin/bash
BUILD      ?= build
BUILD_TYPE ?= RelWithDebInfo
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=
CTEST_ARGS ?=

.PHONY: all deps configure build demo demo-protocol test test-asan test-tsan fuzz bench clean

all: build

# Install whatever packages.txt lists and dpkg does not have. Idempotent and quiet when nothing is missing.
deps:
	@missing=$$(grep -vE '^\s*(#|$$)' packages.txt | while read -r p; do \
	    dpkg-query -W -f='$${Status}\n' "$$p" 2>/dev/null | grep -q 'install ok installed' || echo "$$p"; done); \
	if [ -n "$$missing" ]; then \
	  echo "mvhsi: installing missing Debian packages:" $$missing; \
	  if [ "$$(id -u)" -eq 0 ]; then SUDO=; elif command -v sudo >/dev/null; then SUDO=sudo; \
	  else echo "mvhsi: run as root (or install sudo) to install:" $$missing >&2; exit 1; fi; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq --no-install-recommends $$missing >/dev/null \
	    || { echo "mvhsi: apt-get install failed" >&2; exit 1; }; \
	fi

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) -DMVHSI_WERROR=ON $(CMAKE_ARGS) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# Start mvhsid on the simulated rig, run one capture with mvhsictl, process it, print where the results are.
demo: build
	@tools/demo.sh $(BUILD)

# The occlusion protocol on the simulated rig at a scaled clock, then its report (docs/protocols.md).
demo-protocol: build
	@tools/demo_protocol.sh $(BUILD)

# Build and run the whole test suite through ctest (unit, integration, daemon end-to-end), then the daemon's
# concurrency tests under ThreadSanitizer in their own tree (test-tsan).
test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)
	@$(MAKE) --no-print-directory test-tsan

# The daemon's concurrency tests (controller, event hub, preview, device manager, processing, sequencer,
# protocol runner) under ThreadSanitizer, built in build-tsan/ (tools/run-tsan.sh).
test-tsan: deps
	@tools/run-tsan.sh build-tsan $(JOBS)

# The same suite under AddressSanitizer + UndefinedBehaviorSanitizer, in its own build tree.
test-asan:
	@$(MAKE) --no-print-directory test BUILD=build-asan BUILD_TYPE=Debug CMAKE_ARGS="-DMVHSI_SANITIZE=ON $(CMAKE_ARGS)"

# Bounded libFuzzer run of every parser fuzz target (tests/fuzz, docs/security.md): a clang build of only the
# parser libraries in its own tree, then FUZZ_SECONDS per target; prints executions per target. Not part of
# `make test` (which replays the corpora with the g++ build): the clang build alone exceeds the CI budget.
FUZZ_BUILD   ?= build-fuzz
FUZZ_SECONDS ?= 20
fuzz: deps
	@command -v clang++ >/dev/null && [ -n "$$(clang++ -print-file-name=libclang_rt.fuzzer-x86_64.a | grep /)" ] || \
	  { echo "mvhsi: make fuzz needs clang with libFuzzer: apt-get install -y clang" >&2; exit 1; }
	@cmake -S . -B $(FUZZ_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
	  -DCMAKE_CXX_COMPILER=clang++ -DMVHSI_FUZZ=ON -DMVHSI_BUILD_BENCHMARKS=OFF $(CMAKE_ARGS) >/dev/null
	@cmake --build $(FUZZ_BUILD) -j $(JOBS) --target mvhsi_fuzzers
	@tools/run-fuzzers.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

# Google Benchmark programs (speed goals are ratios against a baseline measured in the same run).
bench: build
	@tools/run-benchmarks.sh $(BUILD)

clean:
	rm -rf $(BUILD) build-asan build-tsan build-fuzz
