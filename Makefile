# Convenience front end over CMake. `make run` renders the built-in scene to
# prism.png; `make test` builds and runs every test.
BUILD ?= build
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
# The compiler of `make build`: Clang 16 with its profile-guided optimization
# renders Whitted's scene about 8% faster (wall, 1 thread) than GCC 12 with
# LTO and PGO, the same bits (docs/performance.md, session 17). PRISM_CC=gcc
# builds with GCC.
PRISM_CC ?= clang-16
DEBIAN_PACKAGES = build-essential cmake pkg-config clang libclang-rt-14-dev clang-16 llvm-16 libclang-rt-16-dev libpng-dev libstb-dev libopenexr-dev libjpeg-dev libcmocka-dev imagemagick libopenmpi-dev openmpi-bin \
                  libcjson-dev libmicrohttpd-dev libjs-three chromium chromium-driver python3-selenium

.PHONY: all deps build run test asan fuzz clean

all: build

deps:
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null || exit 1; \
	  else \
	    echo "missing packages; run: sudo apt-get install -y$$missing"; exit 1; \
	  fi; \
	fi

build: deps
	@CC=$(PRISM_CC) cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

run: build
	$(BUILD)/prism render -o prism.png

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (clang).
asan: deps
	@CC=clang cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DPRISM_SANITIZE=ON -DPRISM_WERROR=ON >/dev/null
	@cmake --build build-asan -j $(JOBS)
	cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS)

# Each libFuzzer target for FUZZ_SECONDS in turn (fuzz/README.md).
FUZZ_SECONDS ?= 1800
fuzz: deps
	fuzz/build.sh
	fuzz/make_seeds.sh
	for t in ray ply obj texture; do fuzz/run.sh $$t $(FUZZ_SECONDS) || exit 1; done

clean:
	rm -rf $(BUILD) build-asan fuzz/build fuzz/corpus fuzz/corpus-seed fuzz/artifacts
