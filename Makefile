# meshmark: the two commands are `make demo` and `make test`.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
export MESHMARK_CORPUS ?= $(abspath ../shared/corpus)

.PHONY: all deps build demo test test-cpp test-sanitize test-python test-wasm test-web fuzz bench renders clean

all: build

deps:
	@scripts/setup-deps.sh

$(BUILD)/build.ninja: CMakeLists.txt | deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

# Builds only what the demo runs: the command-line program and the fixture maker.
demo: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS) --target meshmark_cli meshmark_fixture
	@scripts/demo.sh $(BUILD)

# Every suite; each prints its runner's summary line.
test: test-cpp test-sanitize test-python test-wasm test-web

test-cpp: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The readers under ASan + UBSan (gcc) over the hostile cases and the fuzz regressions.
test-sanitize: build
	tests/fuzz/run-sanitized.sh $(BUILD)

# Each reader's libFuzzer target for FUZZ_SECONDS (default 60) under ASan + UBSan.
FUZZ_SECONDS ?= 60
fuzz:
	@scripts/setup-deps.sh --fuzz
	FUZZ_SECONDS=$(FUZZ_SECONDS) tests/fuzz/run-fuzz.sh $(BUILD)

test-python: build
	@if [ -x tests/run-python.sh ]; then tests/run-python.sh $(BUILD); else echo "python suite: not present"; fi

test-wasm: build
	@if [ -x tests/run-wasm.sh ]; then tests/run-wasm.sh $(BUILD); else echo "wasm suite: not present"; fi

test-web: build
	@if [ -x tests/run-web.sh ]; then tests/run-web.sh $(BUILD); else echo "web suite: not present"; fi

bench: build
	$(BUILD)/bin/meshmark-bench

# Before/after renders of marked corpus assets for docs/gltf.md (documentation,
# not a test): writes docs/renders/*.png and docs/renders/renders.json.
renders: build
	tools/render/make-renders.sh $(BUILD)

clean:
	rm -rf $(BUILD)
