# Entry points for newcomers and CI. Each target installs what is missing
# (scripts/setup), configures with a CMake preset and builds.
PRESET ?= release
CMAKE_ARGS ?=
ifeq ($(CI),true)
  CMAKE_ARGS += -DFLEETPICK_WERROR=ON
endif
BIN = build/$(PRESET)/apps/fleetpick/fleetpick

.PHONY: all setup configure build run test test-asan bench fuzz format tidy clean

all: build

setup:
	@./scripts/setup

configure: setup
	cmake --preset $(PRESET) $(CMAKE_ARGS) >/dev/null

build: configure
	cmake --build --preset $(PRESET)

run: build
	$(BIN) simulate

test: build
	ctest --preset $(PRESET)

test-asan:
	$(MAKE) test PRESET=asan

bench: build
	./scripts/bench

# libFuzzer targets (clang, the fuzz preset), each run for FUZZ_SECONDS.
FUZZ_SECONDS ?= 60
fuzz: setup
	cmake --preset fuzz $(CMAKE_ARGS) >/dev/null
	cmake --build --preset fuzz
	./scripts/fuzz --seconds $(FUZZ_SECONDS)

format:
	find src apps tests bench fuzz -name '*.cpp' -o -name '*.h' | xargs clang-format -i

tidy: configure
	./scripts/tidy build/$(PRESET)

clean:
	rm -rf build
