# uvtool: `make demo` runs the pipeline on data/spot.obj into out/, `make test` runs the tests.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
NODE_TOOLS := tests/js/node_modules/.package-lock.json
NUMBA_STAMP := $(VENV)/.numba-cache
BYTECODE_STAMP := $(VENV)/.bytecode

.PHONY: demo test test-fast fuzz install node-tools bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]' --config-settings editable_mode=compat
	@# The KTX2 encoder has wheels for CPython 3.11-3.13 on x86-64 Linux only: optional elsewhere.
	$(BIN)/python -m pip install --quiet -e '.[ktx2]' --config-settings editable_mode=compat || echo "note: alktx2 not installable here; --mipmaps ktx2 is unavailable" >&2
	$(BIN)/python -m pip install --quiet -e '.[ao]' --config-settings editable_mode=compat || echo "note: embreex not installable here; --source ao is unavailable" >&2
	touch $(STAMP)
	@touch $(NUMBA_STAMP)  # a fresh install has no stale kernels: what CI warms up before the tests stays

install: $(STAMP) $(BYTECODE_STAMP)

# numba's disk cache checks only each kernel's own file: a kernel that inlines or calls one from another file
# keeps the old machine code when only that file changes. So when any uvtool source is newer than the last
# clearing (or the install), every cached kernel goes (they recompile on first use).
$(NUMBA_STAMP): $(shell find uvtool -name '*.py')
	@find uvtool \( -name '*.nbi' -o -name '*.nbc' \) -delete
	@touch $@

# Bytecode for every module, written once here: where PYTHONDONTWRITEBYTECODE is set (this project's
# machines, many container images) Python would compile each module from source in every process
# (`uvtool info` 0.18 -> 0.15 s, an unwrap's imports ~70 ms); it still reads the .pyc files, and
# recompiles in memory only a module edited since. A (non-editable) pip install compiles them too.
$(BYTECODE_STAMP): $(STAMP) $(shell find uvtool -name '*.py')
	@$(BIN)/python -m compileall -q uvtool
	@touch $@

# The Khronos glTF-Validator and the MikkTSpace reference (npm). Skipped, with a note, where npm is missing:
# their tests then skip locally and fail under CI=true. Reinstalled when the lock file changes.
node-tools:
	@if [ -f $(NODE_TOOLS) ] && [ $(NODE_TOOLS) -nt tests/js/package-lock.json ]; then :; \
	elif command -v npm >/dev/null 2>&1; then cd tests/js && npm ci --no-audit --no-fund --silent; \
	else echo "note: npm not found; glTF validation tests will be skipped" >&2; fi

# The demo runs the whole pipeline that exists, with the commands a user would type.
demo: $(STAMP) $(NUMBA_STAMP) $(BYTECODE_STAMP)
	@mkdir -p out
	$(BIN)/uvtool info data/spot.obj --json > out/spot.info.json
	$(BIN)/uvtool convert data/spot.obj out/spot.glb --texture data/spot_texture.png
	$(BIN)/uvtool seams data/spot.obj --json > out/spot.seams.json
	$(BIN)/uvtool project spherical data/spot.obj -o out/spot_spherical.glb --texture data/spot_texture.png \
	    --report out/spot_spherical.project.json
	$(BIN)/uvtool project cubemap data/spot.obj -o out/spot_cubemap.glb --layout cross --report out/spot_cubemap.project.json
	$(BIN)/uvtool unwrap auto data/spot.obj -o out/spot_auto.glb --report out/spot_auto.unwrap.json
	$(BIN)/uvtool analyze data/spot.obj -o out/spot.report.json
	$(BIN)/uvtool analyze out/spot_auto.glb -o out/spot_auto.report.json
	$(BIN)/uvtool plot out/spot_auto.glb -o out/spot_auto.layout.png --color stretch
	$(BIN)/uvtool bake out/spot_auto.glb -o out/spot_marble.glb --source marble --resolution 1024 --frequency 6 \
	    --report out/spot_marble.bake.json
	$(BIN)/uvtool bake out/spot_auto.glb -o out/spot_textured.glb --source transfer --from out/spot.glb \
	    --report out/spot_textured.bake.json
	$(BIN)/uvtool bake out/spot_textured.glb -o out/spot_bumps.glb --source normal:turbulence --frequency 16 \
	    --bump-height 0.03 --report out/spot_bumps.bake.json
	$(BIN)/uvtool render out/spot_bumps.glb -o out/spot_bumps.render.png --shadows --size 800x600 \
	    --report out/spot_bumps.render.json
	$(BIN)/uvtool plot out/spot_auto.glb -o out/spot_auto.mipclash.png --color mip-clash:4
	$(BIN)/uvtool analyze out/spot_spherical.glb -o out/spot_spherical.report.json
	$(BIN)/uvtool analyze out/spot_cubemap.glb -o out/spot_cubemap.report.json
	$(BIN)/uvtool batch data tests/data -o out/batch --steps "unwrap auto; analyze --resolution 512" --jobs 2 \
	    --quiet > out/batch.summary.json || test $$? -eq 1
	@echo "demo: results in out/"; ls out

test: $(STAMP) $(NUMBA_STAMP) $(BYTECODE_STAMP) node-tools
	$(BIN)/python -m pytest -q

# Everything but the tests marked slow: under a minute, for the edit-test loop.
test-fast: $(STAMP) $(NUMBA_STAMP) $(BYTECODE_STAMP) node-tools
	$(BIN)/python -m pytest -q -m "not slow"

# The reader fuzzer with 5,000 mutated files per format and 500 random meshes per stage property
# (the test suite runs 60 and 25).
fuzz: $(STAMP) $(NUMBA_STAMP) $(BYTECODE_STAMP)
	UVTOOL_FUZZ_CASES=5000 UVTOOL_PROPERTY_EXAMPLES=500 $(BIN)/python -m pytest -q tests/test_fuzz.py \
	    tests/test_properties.py -p no:cacheprovider

bench: $(STAMP) $(NUMBA_STAMP) $(BYTECODE_STAMP)
	@for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf out .pytest_cache
