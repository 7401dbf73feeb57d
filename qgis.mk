# QGIS plugin targets; the main Makefile does `include qgis.mk`.
#   make release      -> dist/thermogis_qgis-<version>.zip: the plugin + the thermogis wheel + the
#                        dependency wheels Debian 12 lacks (scripts/release.py; what analysts get)
#   make plugin       -> dist/thermogis_qgis-<version>-nowheels.zip (the plugin folder alone)
#   make qgis-env     -> .venv-qgis: Debian's QGIS + the thermogis wheel (scripts/qgis-env.sh)
#   make test-qgis    -> the plugin tests inside a headless QGIS
PLUGIN_SRC ?= qgis_plugin/thermogis_qgis
PLUGIN_DIST ?= dist
PLUGIN_PYTHON ?= python3
QGIS_VENV ?= .venv-qgis

.PHONY: plugin release qgis-env test-qgis

plugin:
	@$(PLUGIN_PYTHON) scripts/plugin_zip.py --src $(PLUGIN_SRC) --out $(PLUGIN_DIST)

# The wheel is rebuilt (maturin build --release) only when a source is newer than dist/wheels'.
release:
	@$(PLUGIN_PYTHON) scripts/release.py --src $(PLUGIN_SRC) --out $(PLUGIN_DIST)

qgis-env:
	THERMOGIS_QGIS_VENV=$(abspath $(QGIS_VENV)) bash scripts/qgis-env.sh

test-qgis: qgis-env
	QT_QPA_PLATFORM=offscreen $(QGIS_VENV)/bin/python -m pytest tests/qgis -p no:cacheprovider
