# breathless-kit. Quick start: `make demo`, `make test`. Python >= 3.11, pip and make.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check -q
STAMP  := $(VENV)/.installed
# pip's noise: find-links warnings of this machine's pip config, and the one known
# dependency exception of mediapipe (see environment.txt), reported by `make setup` itself.
QUIET  := grep -v -E "^WARNING: Location|dependency resolver does not currently|^mediapipe 0\.10\.14 requires" || true
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: setup samples demo test fuzz bench lab chromium iproute2 clean driver-kills test-loaded rehearse-workday

setup: $(STAMP) samples

# The sample shows' songs (media/show/*/music/*.wav) are rendered here, not kept in git: a few
# seconds the first time (numpy only, nothing downloaded), then only when missing or changed.
samples: $(STAMP)
	@$(PY) -m breathless_kit.show.samples --music media/show

# mediapipe 0.10.14 is installed without its declared dependencies: see environment.txt.
$(STAMP): environment.txt pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "breathless-kit needs Python >= 3.11")'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "setting up $(VENV) (first time: a few minutes)"
	@$(PIP) install -r environment.txt 2>&1 | $(QUIET)
	@$(PY) -c 'import numpy, yourdfpy, meshcat, rtde_control' || { echo "installing environment.txt failed"; exit 1; }
	@$(PIP) install --no-deps mediapipe==0.10.14 2>&1 | $(QUIET)
	@$(PIP) install --no-deps -e . 2>&1 | $(QUIET)
	@$(PY) -c 'import breathless_kit, mediapipe' || { echo "installing the kit failed"; exit 1; }
	@echo "compiling librosa's beat tracker (numba, once: about 30 s)"
	@$(PY) -c 'from breathless_kit.music import warm_up; warm_up()' || { echo "librosa's beat tracker does not run"; exit 1; }
	@if $(PY) -m pip check 2>&1 | grep -v -E "^mediapipe 0\.10\.14 requires (jax|jaxlib|opencv-contrib-python),|^No broken" \
	  | grep .; then echo "pip check: unexpected problems (above)"; exit 1; fi
	@echo "environment ready (pip check: only mediapipe's unused jax/opencv-contrib, see environment.txt)"
	@touch $(STAMP)

demo: setup
	@$(VENV)/bin/breathless demo

# A Debian tool the tests need: $(call debian_tool,COMMAND,PACKAGE,WHAT FOR,OTHERWISE) installs
# PACKAGE as root when COMMAND is missing; without root it runs OTHERWISE (no commas in the words).
debian_tool = command -v $(1) >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's $(2) for $(3)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(2) >/dev/null; \
	  else \
	    $(4); \
	  fi; }

# Browser tests need Debian's chromium; as root it is installed here, otherwise we say how.
chromium:
	@$(call debian_tool,chromium,chromium,the browser tests,echo "the browser tests need Chromium: run  sudo apt-get install chromium"; exit 1)

# The LAN tests (tests/test_show_osc_lan.py) build network namespaces with iproute2's `ip`: as
# root it is installed here when missing; without root (or ip) those tests skip and say why.
iproute2:
	@$(call debian_tool,ip,iproute2,the LAN tests,echo "the LAN tests (network namespaces) need root and iproute2: they will skip")

# The tests on WORKERS pytest-xdist workers (WORKERS=0: one process, as before): much of the
# suite's time is waiting (emulator processes, JupyterLab, Chromium, restarts), so two workers
# overlap much of it even on two cores. tests/conftest.py keeps each test file on one worker (its
# fixtures, its emulators' loopback addresses), the files on the shared JupyterLab together, and
# hands out the longest first (--no-loadscope-reorder: xdist would order them by test count).
WORKERS ?= 2
XDIST   := -n $(WORKERS) $(if $(filter-out 0,$(WORKERS)),--dist loadgroup --no-loadscope-reorder)
test: setup chromium iproute2
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) -m pytest -q $(XDIST) tests
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) -m pytest -q $(XDIST) --nbmake --nbmake-timeout=300 notebooks

# `make test` with a busy process on every core beside it (HOGS=N for another count): the
# loaded laptop of a show night. Same tests, same timeouts, same workers.
HOGS ?=
test-loaded: setup chromium iproute2
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) tests/cpu_hogs.py $(if $(HOGS),-n $(HOGS)) -- $(PY) -m pytest -q $(XDIST) tests
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) tests/cpu_hogs.py $(if $(HOGS),-n $(HOGS)) -- \
	  $(PY) -m pytest -q $(XDIST) --nbmake --nbmake-timeout=300 notebooks

# The fuzz suite with many more generated examples, the 10^7-row CSV and the 24-hour motif
# (a few minutes; `make test` runs the same tests with fewer examples).
fuzz: setup
	@BREATHLESS_FUZZ=long CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) -m pytest -q tests/test_fuzz_formats.py \
	  tests/test_fuzz_hostile.py tests/test_fuzz_memory.py tests/test_fuzz_emulator.py

bench: setup
	@$(PY) -m benchmarks

# The show against the controller emulator with its driver killed 20 times (make test: 4 times).
driver-kills: setup
	@BREATHLESS_KILLS=20 $(PY) -m pytest -q tests/test_robot_watchdog.py -k outlives

# The shipped eight-hour workday rehearsed through five faults, to its end, alone (about 70 s of CPU;
# make test runs the same test).
rehearse-workday: setup
	@CI=$${CI:-1} SDL_AUDIODRIVER=dummy $(PY) -m pytest -q tests/test_samples_workday.py

# JupyterLab on 127.0.0.1 with a fresh token, printed with its URL; as root (containers,
# cloud boxes) it passes --allow-root and says so. From another machine: ssh -L PORT:127.0.0.1:PORT.
LAB_PORT ?= 8888
LAB_DIR  ?= notebooks
LAB_ARGS ?=
lab: setup
	@token=$$($(PY) -c 'import secrets; print(secrets.token_hex(24))'); \
	root=; if [ "$$(id -u)" = 0 ]; then root=--allow-root; \
	  echo "running as root (a container or a cloud box?): passing --allow-root to JupyterLab"; fi; \
	echo "JupyterLab: http://127.0.0.1:$(LAB_PORT)/lab?token=$$token"; \
	echo "  (another machine: ssh -L $(LAB_PORT):127.0.0.1:$(LAB_PORT) THIS_HOST, then open the same URL)"; \
	JUPYTER_TOKEN=$$token exec $(VENV)/bin/jupyter lab --ip=127.0.0.1 --port=$(LAB_PORT) \
	  --ServerApp.port_retries=0 --notebook-dir=$(LAB_DIR) $$root $(LAB_ARGS)

clean:
	rm -rf out .pytest_cache
