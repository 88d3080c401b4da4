# Thin wrapper around CMake presets. The two commands of the README:
#   make demo   install what is missing, build, run the paper study into notebooks_out/paper
#   make test   install what is missing, build, run the whole test suite
PRESET ?= release
BUILD  := build/$(PRESET)
JOBS   ?= $(shell nproc)

.PHONY: all deps configure build demo test bench asan clean

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

demo: build
	$(BUILD)/apps/mskstab study --out notebooks_out/paper

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

bench: build
	$(BUILD)/bench/bench

asan:
	$(MAKE) test PRESET=asan

clean:
	rm -rf build
