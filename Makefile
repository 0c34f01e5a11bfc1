# breathless-kit. Quick start: `make demo`, `make test`. Python >= 3.11, pip and make.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check -q
STAMP  := $(VENV)/.installed
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: setup demo test unit notebooks bench lab chromium clean

setup: $(STAMP)

# mediapipe 0.10.14 is installed without its declared dependencies: see environment.txt.
$(STAMP): environment.txt pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "breathless-kit needs Python >= 3.11")'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "setting up $(VENV) (first time: a few minutes)"
	@$(PIP) install -r environment.txt 2>&1 | grep -v "^WARNING: Location" || true
	@$(PY) -c 'import numpy, yourdfpy, meshcat, rtde_control' || { echo "installing environment.txt failed"; exit 1; }
	@$(PIP) install --no-deps mediapipe==0.10.14 2>&1 | grep -v "^WARNING: Location" || true
	@$(PIP) install --no-deps -e . 2>&1 | grep -v "^WARNING: Location" || true
	@$(PY) -c 'import breathless_kit, mediapipe' || { echo "installing the kit failed"; exit 1; }
	@touch $(STAMP)

demo: setup
	@$(VENV)/bin/breathless demo

# Browser tests need Debian's chromium; as root it is installed here, otherwise we say how.
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's chromium for the browser tests"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "the browser tests need Chromium: run  sudo apt-get install chromium"; exit 1; \
	  fi; }

test: setup chromium
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) -m pytest -q tests
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) -m pytest -q --nbmake --nbmake-timeout=300 notebooks

bench: setup
	@$(PY) -m benchmarks

lab: setup
	@$(VENV)/bin/jupyter lab --ip=127.0.0.1 --notebook-dir=notebooks

clean:
	rm -rf out .pytest_cache
