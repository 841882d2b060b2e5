# vins: the two commands of the README, plus the pieces they are made of.
#   make test    install what is missing, build with ROS (colcon) and without (plain CMake), run every test
#   make build   install what is missing, colcon build into install/
#   make demo    build, generate the default sequence, run the nodes on its bag, evaluate
#   make sanitize  the core under ASan + UBSan in build/asan: its ctest and vins_run (not in test)
#   make fuzz    the libFuzzer targets (clang) in build/fuzz, FUZZ_SECONDS (60) each (not in test)
#   make long    30 min of loops through vins_run (memory, resets, pose graph), then fuzz (not in test)
#   make test-arm64  the core cross-built for arm64 in build/arm64, its ctest under qemu (not in test)
# Debian's tools come first on PATH: a pyenv python3 breaks catkin (no catkin_pkg).
SHELL := /bin/bash
export PATH := /usr/bin:/bin:/usr/sbin:/sbin:$(PATH)

ROOT       := $(CURDIR)
JOBS       ?= $(shell nproc)
BUILD_TYPE ?= Release
CORE_DIR   := $(ROOT)/build/core
# The colcon build holds the nodes and the ROS tests; the ROS-free tests are built and run once, in
# the plain build (VINS_BUILD_CORE_TESTS=OFF here: compiling them twice doubled the build time).
COLCON_ARGS := --event-handlers console_direct+ --cmake-args -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) -DVINS_WERROR=ON \
  -DVINS_BUILD_TESTS=ON -DVINS_BUILD_CORE_TESTS=OFF

.PHONY: all deps deps-core build build-core test test-core test-ros demo rviz-check sanitize fuzz \
  long test-arm64 clean help

all: build

help:
	@sed -n '2,9p' Makefile

deps:
	@bash scripts/install_deps.sh

deps-core:
	@bash scripts/install_deps.sh --core-only

# colcon build of the catkin package into install/ (what `source install/setup.bash` uses).
build: deps
	@mkdir -p build && touch build/COLCON_IGNORE
	colcon build $(COLCON_ARGS)

# Plain CMake build of the ROS-free cores and their tests.
build-core: deps-core
	cmake -S . -B $(CORE_DIR) -DVINS_BUILD_ROS=OFF -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) -DVINS_WERROR=ON
	cmake --build $(CORE_DIR) -j$(JOBS)

test-core: build-core
	bash scripts/run_ctest.sh core $(CORE_DIR)

test-ros: build
	source install/setup.bash && bash scripts/run_ctest.sh ros $(ROOT)/build/vins

# Every test, both builds; ends with one line "total: N passed, N failed[, N skipped]".
test: deps
	@$(MAKE) --no-print-directory build-core build
	@rm -f build/ctest_*.summary
	@status=0; \
	bash scripts/run_ctest.sh core $(CORE_DIR) || status=1; \
	( source install/setup.bash && bash scripts/run_ctest.sh ros $(ROOT)/build/vins ) || status=1; \
	bash scripts/run_ctest.sh --total; exit $$status

# The ROS way on the default generated sequence: roslaunch + rosbag play, then ATE and plots.
demo: build
	bash scripts/demo.sh

# rviz for real under Xvfb while a generated bag plays; screenshot in build/rviz_check/.
rviz-check: build
	@bash scripts/install_deps.sh --viewer
	bash scripts/rviz_check.sh

# The core built with -fsanitize=address,undefined (gcc) in build/asan: ctest + vins_run.
sanitize: deps-core
	JOBS=$(JOBS) bash scripts/sanitize.sh $(ROOT)/build/asan

# Config and message fuzzers under ASan + UBSan (scripts/fuzz.sh; crashes in build/fuzz/crashes/).
fuzz:
	@bash scripts/install_deps.sh --fuzz
	bash scripts/fuzz.sh $(or $(FUZZ_SECONDS),60)

# The long run (scripts/long_run.sh; LONG_RUN_MINUTES=3 for a quick check), then the fuzzers
# (FUZZ_SECONDS per target, 300 there).
long: build-core
	@bash scripts/install_deps.sh --fuzz
	bash scripts/long_run.sh

# The core and its tests cross-built for arm64 against an arm64 root of Debian's packages
# (build/arm64/sysroot, made once), ctest through qemu-aarch64-static; times each phase.
test-arm64:
	JOBS=$(JOBS) bash scripts/test_arm64.sh

clean:
	rm -rf build/core build/vins install log
