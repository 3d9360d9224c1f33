# Parapose — `make help` lists the targets. Everything runs inside .venv, created on first use.
SHELL := /bin/bash
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BUILT := $(VENV)/.parapose-built
RUST_SOURCES := Cargo.toml Cargo.lock $(shell find crates -name '*.rs' -o -name Cargo.toml)
PY_SOURCES := pyproject.toml $(shell find python/parapose -name '*.toml')
OUT ?= out/demo
DIST ?= dist

.PHONY: help demo test lint bench fuzz install wheel clean browser view-client

help: ## List the targets
	@grep -hE '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*## "} {printf "  make %-8s %s\n", $$1, $$2}'

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(BUILT): $(PY) $(RUST_SOURCES) $(PY_SOURCES)
	@echo "building parapose (Rust extension, release) into $(VENV) ..."
	$(PY) -m pip install --quiet -e '.[test,lint,bench]'
	@touch $@

install: $(BUILT) ## Create .venv and build/install parapose with its test, lint and bench extras

wheel: $(PY) ## Build the wheel (abi3: one wheel for every CPython >= 3.10) and the sdist into dist/ (DIST=folder to change)
	$(PY) -m pip install --quiet 'maturin>=1.7,<2'
	$(VENV)/bin/maturin build --release --out $(DIST)
	$(VENV)/bin/maturin sdist --out $(DIST)

demo: $(BUILT) ## Run the main job on the built-in robot (writes $(OUT)/)
	$(VENV)/bin/parapose demo --out $(OUT)

CHROMIUM := $(firstword $(shell command -v chromium chromium-browser 2>/dev/null))
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
browser: ## Debian's Chromium for the report pages' browser tests (apt-get, once; skipped when on PATH)
	@if [ -n "$(CHROMIUM)" ]; then echo "chromium: $(CHROMIUM)"; \
	elif command -v apt-get >/dev/null; then \
		echo "installing Debian's chromium (apt-get) for tests/test_reports_browser.py ..."; \
		$(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
			$(SUDO) apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null; \
	else echo "no apt-get: install Chromium by hand, or tests/test_reports_browser.py is skipped"; fi

# The live view's tests use Foxglove's own WebSocket client under Node (tests/view_client): Node and
# npm from Debian when missing, the pinned packages from the lock file, once (the stamp).
VIEW_CLIENT := tests/view_client/node_modules/.parapose-installed
$(VIEW_CLIENT): tests/view_client/package.json tests/view_client/package-lock.json
	command -v npm >/dev/null || ($(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
		$(SUDO) apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null)
	npm ci --prefix tests/view_client --no-audit --no-fund --loglevel=error
	@touch $@

view-client: $(VIEW_CLIENT) ## Install the Foxglove WebSocket client of the live-view tests (Node, npm ci)

# Timed apart: the test binaries' build, their run, and pytest with its 25 slowest tests listed.
test: $(BUILT) browser $(VIEW_CLIENT) ## Rust tests (cargo test) and Python tests (pytest)
	time cargo test --quiet --no-run
	time cargo test --quiet
	time $(PY) -m pytest -q --durations=25

lint: $(BUILT) ## rustfmt, clippy -D warnings, ruff (check and format), the _core.pyi stub checked against the build, mypy, the import layers (import-linter)
	cargo fmt --all --check
	cargo clippy --workspace --all-targets --quiet -- -D warnings
	$(VENV)/bin/ruff check python tests benches examples
	$(VENV)/bin/ruff format --check python tests benches examples
	$(PY) -m mypy.stubtest parapose._core
	$(PY) -m mypy python/parapose
	$(VENV)/bin/lint-imports

bench: $(BUILT) ## Criterion benches (Rust) and side-by-side Python benches against NumPy/SciPy
	cargo bench -p parapose-core --bench kinematics --bench simulation --bench protocol
	$(PY) benches/bench_kinematics.py
	$(PY) benches/bench_simulation.py
	$(PY) benches/bench_tune.py
	$(PY) benches/bench_calibrate.py
	$(PY) benches/bench_identify.py
	$(PY) benches/bench_dynamixel.py
	$(PY) benches/bench_protocol.py
	$(PY) benches/bench_run_emulated.py
	$(PY) benches/bench_actuator_driver.py
	$(PY) benches/cascade_smoothing.py
	$(PY) benches/bench_canopen.py

FUZZ_INPUTS ?= 1000000
FUZZ_SEED ?= 1
fuzz: ## Fuzz every wire-format decoder: FUZZ_INPUTS (10^6) seeded inputs each, counts by reason
	cargo bench -p parapose-core --bench protocol_fuzz -- --inputs $(FUZZ_INPUTS) --seed $(FUZZ_SEED)

clean: ## Remove build products, the venv and demo output
	rm -rf target $(VENV) out dist python/parapose/_core*.so
