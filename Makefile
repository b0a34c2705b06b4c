# Set-up and the two entry points. `make run` and `make test` work on a fresh
# machine: they install the apt packages open3d needs, make .venv and install the
# pinned packages (requirements.lock) and this package. The tests also need
# Node.js for the Khronos glTF validator and playwright-core (tests/js, pinned by its
# package-lock), and Debian's chromium for the browser tests.
PY ?= python3
VENV := .venv
APT_PACKAGES := libusb-1.0-0 libgomp1

JS := tests/js
WEB := kimono_pipeline/web
PORT ?= 8765

.PHONY: setup setup-test setup-web run serve test lint raw-scans clean

$(VENV)/.installed: requirements.lock pyproject.toml
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing apt packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq $$missing; \
	fi
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -r requirements.lock
	$(VENV)/bin/pip install -q --no-deps -e .
	touch $@

# the browser tests drive Debian's chromium with playwright-core (no browser download)
$(JS)/node_modules/.installed: $(JS)/package.json $(JS)/package-lock.json
	@missing=""; command -v npm >/dev/null 2>&1 || missing="nodejs npm"; \
	[ -x /usr/bin/chromium ] || missing="$$missing chromium"; \
	if [ -n "$$missing" ]; then \
	  echo "installing apt packages: $$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq $$missing; \
	fi
	npm ci --prefix $(JS) --no-audit --no-fund --loglevel=error
	touch $@

# three.js for the pages of `kimono-pipeline serve`, served from here (no internet needed)
$(WEB)/node_modules/.installed: $(WEB)/package.json $(WEB)/package-lock.json
	@command -v npm >/dev/null 2>&1 || { \
	  echo "installing apt packages: nodejs npm"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq nodejs npm; }
	npm ci --prefix $(WEB) --no-audit --no-fund --loglevel=error
	touch $@

setup: $(VENV)/.installed

setup-web: $(WEB)/node_modules/.installed

setup-test: setup setup-web $(JS)/node_modules/.installed

run: setup
	$(VENV)/bin/snakemake --cores 2

# the try-on page on http://127.0.0.1:$(PORT)/ (after the main job has built the library)
serve: run setup-web
	$(VENV)/bin/kimono-pipeline serve --library results/library/library.npz --port $(PORT)

test: setup-test
	$(VENV)/bin/ruff check kimono_pipeline tests workflow/scripts
	$(VENV)/bin/ruff format --check kimono_pipeline tests workflow/scripts
	$(VENV)/bin/python -m pytest -q --durations=20

raw-scans: setup
	$(VENV)/bin/kimono-pipeline make-raw-scans --out raw_scans

clean:
	rm -rf results logs .snakemake benchmarks/rule_benchmarks
