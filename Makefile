# Set-up and the two entry points. `make run` and `make test` work on a fresh
# machine: they install the apt packages open3d needs, make .venv and install the
# pinned packages (requirements.lock) and this package. The tests also need
# Node.js for the Khronos glTF validator and playwright-core (tests/js, pinned by its
# package-lock), and Debian's chromium for the browser tests.
PY ?= python3
VENV := .venv
APT_PACKAGES := libusb-1.0-0 libgomp1

JS := tests/js
WEB := kimono_pipeline/serve/web
PORT ?= 8765

.PHONY: setup setup-test run serve test lint raw-scans clean vendor-three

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

# three.js for the pages of `kimono-pipeline serve` ships in the package
# ($(WEB)/vendor/three: the files the pages load, at the version $(WEB)/package.json
# pins). A maintainer refreshes them after changing that pin:
THREE_FILES := LICENSE build/three.module.js build/three.core.js \
  examples/jsm/loaders/GLTFLoader.js examples/jsm/controls/OrbitControls.js \
  examples/jsm/utils/BufferGeometryUtils.js examples/jsm/utils/SkeletonUtils.js
vendor-three:
	npm ci --prefix $(WEB) --no-audit --no-fund --loglevel=error
	rm -rf $(WEB)/vendor/three
	for f in $(THREE_FILES); do mkdir -p $(WEB)/vendor/three/$$(dirname $$f); \
	  cp $(WEB)/node_modules/three/$$f $(WEB)/vendor/three/$$f; done
	rm -rf $(WEB)/node_modules

setup: $(VENV)/.installed

setup-test: setup $(JS)/node_modules/.installed

run: setup
	$(VENV)/bin/snakemake --cores 2

# the try-on page on http://127.0.0.1:$(PORT)/ (after the main job has built the library)
serve: run
	$(VENV)/bin/kimono-pipeline serve --library results/library/library.npz --port $(PORT)

test: setup-test
	$(VENV)/bin/ruff check kimono_pipeline tests workflow/scripts
	$(VENV)/bin/ruff format --check kimono_pipeline tests workflow/scripts
	$(VENV)/bin/python -m pytest -q --durations=20

raw-scans: setup
	$(VENV)/bin/kimono-pipeline make-raw-scans --out raw_scans

clean:
	rm -rf results logs .snakemake benchmarks/rule_benchmarks
