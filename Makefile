# ThreeLine plugin: development targets. The repo root is the plugin folder.
# Debian's /usr/bin/qgis_process wrapper is broken, so qgis_process.bin is used;
# the pyenv python3 on PATH cannot see QGIS, so /usr/bin/python3 / the venv are used.

SHELL        := /bin/bash
.SHELLFLAGS  := -eu -o pipefail -c
.DEFAULT_GOAL := test

ROOT         := $(CURDIR)
BUILD        := $(ROOT)/build
VENV         := $(ROOT)/.venv
PY           := $(VENV)/bin/python
SYS_PY       := /usr/bin/python3
QGIS_PROCESS := /usr/bin/qgis_process.bin
QGIS_CONFIG  := $(BUILD)/qgis-config
PLUGINS_DIR  := $(QGIS_CONFIG)/profiles/default/python/plugins
DEMO_DIR     := $(BUILD)/demo
# qgis_process runs Debian's python3: it sees the pip extras (opencv) through PYTHONPATH
PY_VERSION   := $(shell $(SYS_PY) -c "import sys; print('%d.%d' % sys.version_info[:2])")
VENV_SITE    := $(VENV)/lib/python$(PY_VERSION)/site-packages

DEB_PACKAGES := qgis python3-qgis qgis-providers python3-gdal python3-scipy python3-matplotlib xvfb python3-venv

# Environment for every QGIS call: throwaway profile, plugin found through the
# symlink $(PLUGINS_DIR)/threeline -> repo root, `import threeline` works.
QGIS_ENV := QT_QPA_PLATFORM=offscreen \
	QGIS_CUSTOM_CONFIG_PATH=$(QGIS_CONFIG) \
	QGIS_PLUGINPATH=$(PLUGINS_DIR) \
	PYTHONPATH=$(PLUGINS_DIR):$(VENV_SITE)$${PYTHONPATH:+:$$PYTHONPATH} \
	XDG_RUNTIME_DIR=$(BUILD)/xdg-runtime

.PHONY: deps venv profile test demo package lint ins-tables translations help-pages screenshots clean

deps:
	@missing=""; for p in $(DEB_PACKAGES); do \
	  dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -z "$$missing" ]; then echo "deps: all Debian packages present"; exit 0; fi; \
	echo "deps: installing$$missing"; \
	if [ "$$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi; \
	$$SUDO apt-get update; \
	DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y --no-install-recommends $$missing

venv: $(VENV)/.stamp

$(VENV)/.stamp: requirements.txt | deps
	test -x $(PY) || $(SYS_PY) -m venv --system-site-packages $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.txt
	$(PY) -c "import numpy, scipy, cv2, pytest, pytest_qgis, xdist, qgis.core; assert int(numpy.__version__.split('.')[0]) < 2, numpy.__version__"
	touch $@

profile: $(BUILD)/.profile-stamp

$(BUILD)/.profile-stamp: metadata.txt | deps
	mkdir -p $(PLUGINS_DIR) $(BUILD)/xdg-runtime
	chmod 700 $(BUILD)/xdg-runtime
	ln -sfn $(ROOT) $(PLUGINS_DIR)/threeline
	$(QGIS_ENV) $(QGIS_PROCESS) plugins enable threeline >$(BUILD)/profile.log 2>&1 \
	  || grep -q "already enabled" $(BUILD)/profile.log \
	  || { cat $(BUILD)/profile.log; exit 1; }
	$(QGIS_ENV) $(QGIS_PROCESS) list >$(BUILD)/algorithms.txt 2>>$(BUILD)/profile.log
	grep -q 'threeline:validatemission' $(BUILD)/algorithms.txt \
	  || { echo "profile: threeline:validatemission not listed by qgis_process"; cat $(BUILD)/profile.log; exit 1; }
	@echo "profile: $(QGIS_CONFIG) (plugin threeline enabled, threeline:validatemission listed)"
	touch $@

# `make test TESTS="tests/core/test_x.py -k name"` runs a part of the suite (in one
# process); the whole suite runs on one pytest-xdist worker per core, at most 4 (each
# test file whole on one worker: its module fixtures are built once). WORKERS=0: serial.
TESTS ?= tests
WORKERS ?= $(if $(filter tests,$(TESTS)),$(shell n=$$(nproc); [ $$n -gt 4 ] && n=4; echo $$n),0)

test: venv profile
	@rc=0; $(QGIS_ENV) THREELINE_QGIS_CONFIG=$(QGIS_CONFIG) \
	  $(VENV)/bin/pytest -n $(WORKERS) --dist loadfile $(TESTS) || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "test: no tests were collected (pytest exit 5) -> failure"; exit 1; fi; \
	exit $$rc

demo: venv profile
	rm -rf $(DEMO_DIR)
	$(QGIS_ENV) $(PY) scripts/demo.py --out $(DEMO_DIR) --qgis-process $(QGIS_PROCESS)

# the plugin zip for the QGIS plugin repository: build/threeline-<version>.zip
package:
	$(SYS_PY) scripts/package.py --out $(BUILD)

# the translation template i18n/threeline.ts (and a .qm per i18n/threeline_<locale>.ts)
translations:
	$(SYS_PY) scripts/update_translations.py

# the algorithms' help pages docs/help/<name>.html (from the algorithms themselves)
help-pages: venv profile
	$(QGIS_ENV) $(PY) scripts/help_pages.py

# ruff (configured in ruff.toml) over the plugin, tests, scripts and bench
lint: venv
	$(VENV)/bin/ruff check .

# the tables of docs/ins.md (bench/ins_accuracy.py, about 3 min) and the slow tests
# that assert their key statements (tests/core/test_ins_grades.py)
ins-tables: venv profile
	$(QGIS_ENV) OPENBLAS_NUM_THREADS=1 $(PY) bench/ins_accuracy.py --json $(BUILD)/ins_tables.json
	$(QGIS_ENV) THREELINE_SLOW=1 $(VENV)/bin/pytest tests/core/test_ins_grades.py -q

# docs/img/rectify_over_base.png, rectify_rotated_grid.png, ortho_dtm.png drawn by QGIS's
# renderer offscreen from a simulated mini mission (products under build/screens)
screenshots: venv profile
	$(QGIS_ENV) OPENBLAS_NUM_THREADS=1 $(PY) scripts/product_screenshots.py --work $(BUILD)/screens --img docs/img

clean:
	rm -rf $(BUILD) .pytest_cache
	find . -name __pycache__ -type d -prune -not -path './.venv/*' -exec rm -rf {} +
