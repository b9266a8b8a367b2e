# make demo | make test | make bench [SIZE=1920x1080] | make golden | make recordings | make tsan
# make soak [SOAK_FRAMES=200000]
# make check | make fuzz [FUZZ_SECONDS=10]
# make install [PREFIX=/usr/local] [DESTDIR=...] | make deb
# Each first makes sure the Debian packages are there, then configures and builds (Release).
BUILD ?= build
JOBS ?= 2
SIZE ?= 640x480

.PHONY: all deps build test demo bench golden recordings tsan check fuzz soak install deb clean

all: build

deps:
	@cmake/ensure_debian_packages.sh

build: deps
	@if [ ! -f $(BUILD)/CMakeCache.txt ]; then cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release; fi
	cmake --build $(BUILD) -j $(JOBS)

test: build
	tests/run_suite.sh $(BUILD)

# Every style on the bundled street clip (app/demo.sh): with a display live, the next
# every 4 s; without one out/demo/street-STYLE.mp4 and out/demo/contact-sheet.png.
demo: build
	app/demo.sh $(BUILD)

bench: build
	bench/run.sh $(BUILD) $(SIZE)

# Rewrites the golden images from the current renderer; review them before committing.
golden: build
	-CUBISM_UPDATE_GOLDEN=1 $(BUILD)/tests/mosaic_test --gtest_filter='*Golden*' >/dev/null
	$(BUILD)/tests/mosaic_test --gtest_filter='*Golden*'

recordings: build
	recordings/make_recordings.sh $(BUILD)/cubism

# ThreadSanitizer over the engine, the live loop with style switches and the
# CLI, in its own build folder (RelWithDebInfo, -fsanitize=thread); not part
# of `make test`. Fails on any race report outside the suppressed libraries.
TSAN_BUILD ?= build-tsan
tsan: deps
	JOBS=$(JOBS) tests/tsan.sh $(TSAN_BUILD)

# The long soak, not in CI: SOAK_FRAMES frames at 160x120 unpaced through
# every style with style switches, preset recalls and an OSC flood; fails if
# memory grows past 2% or file descriptors or threads leak (tests/soak.sh).
SOAK_FRAMES ?= 200000
soak: build
	tests/soak.sh $(BUILD) $(SOAK_FRAMES)

# AddressSanitizer and UndefinedBehaviorSanitizer over the whole suite (under
# Xvfb) and a short render of every style, in its own build folder
# (RelWithDebInfo at -O1); fails on any report outside the suppressed
# libraries (tests/sanitizer.supp), any failed test or render.
CHECK_BUILD ?= build-check
check: deps
	JOBS=$(JOBS) tests/check.sh $(CHECK_BUILD)

# Each parser's libFuzzer target (tests/fuzz/) for FUZZ_SECONDS, after
# replaying the crash inputs committed there; clang with
# -fsanitize=fuzzer,address,undefined in its own build folder. Fails on a crash.
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 10
fuzz: deps
	JOBS=$(JOBS) tests/fuzz.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

# The program, its data, docs, man page, shell completions and systemd unit
# under PREFIX (cmake/packaging.cmake lists what goes where); DESTDIR stages it.
PREFIX ?= /usr/local
install: build
	DESTDIR=$(DESTDIR) cmake --install $(BUILD) --prefix $(PREFIX)

# The Debian package, BUILD/cubism_VERSION_ARCH.deb (CPack; its dependencies
# are the runtime libraries the program links): `apt-get install ./FILE.deb`.
deb: build
	cd $(BUILD) && cpack -G DEB
	@ls $(BUILD)/cubism_*.deb

clean:
	rm -rf $(BUILD) out
