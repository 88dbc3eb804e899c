# trg: two commands for a fresh Debian 12 machine (root): `make demo` and `make test`.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
DEMO_MAP ?= data/olinda_50m.tif
DEMO_START ?= 5,25
DEMO_GOAL ?= 45,5
OUT ?= out

.PHONY: all deps configure web build demo test bench paper tsan asan fuzz clean

all: build

deps:
	./scripts/install-deps

configure: deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release \
	  -DCMAKE_CXX_COMPILER_LAUNCHER=ccache $(CMAKE_FLAGS)

# the browser viewer (web/, served by `trg serve`): npm ci from the committed lock file, vite build to
# web/dist; skipped while web/dist is newer than its sources
web: web/dist/index.html

web/node_modules/.package-lock.json: web/package.json web/package-lock.json | deps
	cd web && npm ci --no-audit --no-fund

web/dist/index.html: web/node_modules/.package-lock.json web/index.html web/vite.config.js $(wildcard web/src/*)
	cd web && npm run build

build: configure web
	cmake --build $(BUILD) -j $(JOBS)

demo: build
	mkdir -p $(OUT)
	$(BUILD)/trg plan --map $(DEMO_MAP) --start $(DEMO_START) --goal $(DEMO_GOAL) \
	  --out $(OUT)/demo_path.csv --out $(OUT)/demo_path.geojson --out $(OUT)/demo_plan.json \
	  --compare --image $(OUT)/demo.png

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

bench: build
	$(BUILD)/bench/trg_bench $(BENCH_ARGS)

# the paper's experiments on the bundled terrains (docs/results, see docs/results/README.md): per map
# the kinematic screen (docs/results/MAP), then physics with each robot (MuJoCo on JOBS threads,
# docs/results/MAP/physics_ROBOT; hours on 2 cores), each with its matplotlib figures; the wall
# times in docs/results/timing.txt, the summary tables in docs/results/summary.md and claims.md, and three failed
# physics travels replayed with trg traverse in docs/results/failed (traverse.png each)
PAPER_MAPS ?= olinda_50m luxembourg_50m
PAPER_ROBOTS ?= quadruped rover
PAPER_SCENARIOS ?= 100
PAPER_PHYSICS = $(foreach m,$(PAPER_MAPS),$(foreach r,$(PAPER_ROBOTS),docs/results/$(m)/physics_$(r)))
paper: build
	rm -f docs/results/timing.txt
	for m in $(PAPER_MAPS); do \
	  $(BUILD)/trg bench paper --map data/$$m.tif --scenarios $(PAPER_SCENARIOS) --out docs/results/$$m && \
	  /usr/bin/python3 scripts/plot_bench.py docs/results/$$m || exit 1; \
	  for r in $(PAPER_ROBOTS); do \
	    d=docs/results/$$m/physics_$$r; t0=$$(date +%s); l0=$$(cut -d' ' -f1-3 /proc/loadavg); \
	    $(BUILD)/trg bench paper --map data/$$m.tif --scenarios $(PAPER_SCENARIOS) --traversal physics --robot $$r \
	      --threads $(JOBS) --out $$d && /usr/bin/python3 scripts/plot_bench.py $$d || exit 1; \
	    echo "$$m $$r: $$(( $$(date +%s) - t0 )) s wall on $(JOBS) threads, load average $$l0 before, $$(cut -d' ' -f1-3 /proc/loadavg) after" \
	      >> docs/results/timing.txt; \
	  done; \
	done
	/usr/bin/python3 scripts/plot_bench.py --summary $(foreach m,$(PAPER_MAPS),docs/results/$(m)) $(PAPER_PHYSICS) \
	  > docs/results/summary.md
	/usr/bin/python3 scripts/plot_bench.py --claims $(PAPER_PHYSICS) > docs/results/claims.md
	rm -rf docs/results/failed
	/usr/bin/python3 scripts/plot_bench.py --failed 3 docs/results/failed $(PAPER_PHYSICS) | \
	  while read map robot seed path; do \
	    $(BUILD)/trg traverse --map $$map --path $$path --robot $$robot --seed $$seed --out $${path%.json} > $${path%.json}.txt; \
	    test $$? -eq 3 || exit 1; \
	  done

# the concurrent parts (planning service) under ThreadSanitizer: core + service tests only
tsan: deps
	cmake -S . -B $(BUILD)-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTRG_BUILD_APPS=OFF \
	  -DTRG_BUILD_BENCH=OFF -DCMAKE_CXX_FLAGS=-fsanitize=thread -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread \
	  -DCMAKE_CXX_COMPILER_LAUNCHER=ccache
	cmake --build $(BUILD)-tsan -j $(JOBS) --target trg_service_tests
	TSAN_OPTIONS=halt_on_error=1 $(BUILD)-tsan/tests/trg_service_tests

# the tests of the core, the service, the I/O layer and the server under AddressSanitizer +
# UndefinedBehaviorSanitizer (LeakSanitizer included: ASan checks for leaks at exit)
ASAN_TESTS ?= trg_core_tests trg_service_tests trg_io_tests trg_serve_tests
asan: deps
	cmake -S . -B $(BUILD)-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTRG_BUILD_BENCH=OFF -DTRG_BUILD_PYTHON=OFF \
	  "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer" \
	  "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined" "-DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=address,undefined" \
	  -DCMAKE_CXX_COMPILER_LAUNCHER=ccache
	cmake --build $(BUILD)-asan -j $(JOBS) --target $(ASAN_TESTS)
	for t in $(ASAN_TESTS); do \
	  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/scripts/lsan.supp $(BUILD)-asan/tests/$$t || exit 1; \
	done

# libFuzzer targets (clang) for every file loader and the HTTP layer, FUZZ_SECONDS each
FUZZ_SECONDS ?= 60
fuzz: deps
	CC=clang CXX=clang++ cmake -S . -B $(BUILD)-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTRG_BUILD_FUZZ=ON \
	  -DTRG_BUILD_TESTS=OFF -DTRG_BUILD_BENCH=OFF -DTRG_BUILD_PYTHON=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
	  "-DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined"
	cmake --build $(BUILD)-fuzz -j $(JOBS) --target fuzz_graph_file fuzz_params_yaml fuzz_geotiff fuzz_png fuzz_pcd fuzz_ply fuzz_http
	./scripts/run-fuzz $(BUILD)-fuzz $(FUZZ_SECONDS)

clean:
	rm -rf $(BUILD) $(BUILD)-tsan $(BUILD)-asan $(BUILD)-fuzz $(OUT) web/dist
