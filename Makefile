# trg: two commands for a fresh Debian 12 machine (root): `make demo` and `make test`.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
DEMO_MAP ?= data/olinda_50m.tif
DEMO_START ?= 5,25
DEMO_GOAL ?= 45,5
OUT ?= out

.PHONY: all deps configure build demo test bench clean

all: build

deps:
	./scripts/install-deps

configure: deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release \
	  -DCMAKE_CXX_COMPILER_LAUNCHER=ccache $(CMAKE_FLAGS)

build: configure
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

clean:
	rm -rf $(BUILD) $(OUT)
