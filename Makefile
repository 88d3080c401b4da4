# Thin wrapper around CMake presets. The two commands of the README:
#   make demo   install what is missing, build, run the paper study into notebooks_out/paper and
#               execute the notebooks into notebooks_out/notebooks
#   make test   install what is missing, build, run the whole test suite (release, then ASan + UBSan)
PRESET ?= release
BUILD  := build/$(PRESET)
JOBS   ?= $(shell nproc)

.PHONY: all deps configure build build-demo demo notebooks test check bench asan tsan clean

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# What the study and the notebooks need: the command line and the Python package (not the tests).
build-demo: configure
	@cmake --build $(BUILD) -j $(JOBS) --target mskstab_cli mskstab_python

demo: build-demo
	$(BUILD)/apps/mskstab study --out notebooks_out/paper
	bash scripts/run_notebooks.sh $(BUILD)/python notebooks_out/notebooks

# Only the notebooks (executed with the built Python package).
notebooks: build-demo
	bash scripts/run_notebooks.sh $(BUILD)/python notebooks_out/notebooks

# The test command: the suite in the release build, then again under ASan + UBSan.
test:
	@$(MAKE) --no-print-directory check PRESET=release
	@$(MAKE) --no-print-directory check PRESET=asan

# One preset's suite (make check PRESET=asan).
check: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

bench: build
	$(BUILD)/bench/bench

asan:
	@$(MAKE) --no-print-directory check PRESET=asan

# The threaded tests under ThreadSanitizer, built without MPI: the sweep engine and its checkpoint,
# concurrent analyses with their own stops, the basin maps and the Pareto points on threads. Not
# part of `make test` (CI's time); README.md (Development habits) gives its time.
TSAN_TARGETS := test_sweep test_stop test_basin test_design
TSAN_TESTS ?= ^(Sweep|CheckpointTest|Stop|ConvergenceMap|DelaySweep|GainMap|Pareto)\.
# The full-grid comparison and the inference check are the release suite's (hours under TSan).
TSAN_EXCLUDE ?= TheRefinedMapEqualsTheFullGridCellForCell|TheInferenceCheckFindsAndRefinesWhatTheRulesMiss
tsan: deps
	@cmake --preset tsan >/dev/null
	@cmake --build build/tsan -j $(JOBS) --target $(TSAN_TARGETS)
	ctest --test-dir build/tsan --output-on-failure -j $(JOBS) -R '$(TSAN_TESTS)' -E '$(TSAN_EXCLUDE)'

clean:
	rm -rf build
