# QGIS plugin targets; the main Makefile does `include qgis.mk`.
#   make plugin       -> dist/thermogis_qgis-<version>.zip (plugin folder at its root)
#   make qgis-env     -> .venv-qgis: Debian's QGIS + the thermogis wheel (scripts/qgis-env.sh)
#   make test-qgis    -> the plugin tests inside a headless QGIS
PLUGIN_SRC ?= qgis_plugin/thermogis_qgis
PLUGIN_DIST ?= dist
PLUGIN_PYTHON ?= python3
QGIS_VENV ?= .venv-qgis

.PHONY: plugin qgis-env test-qgis

plugin:
	@$(PLUGIN_PYTHON) scripts/plugin_zip.py --src $(PLUGIN_SRC) --out $(PLUGIN_DIST)

qgis-env:
	THERMOGIS_QGIS_VENV=$(abspath $(QGIS_VENV)) bash scripts/qgis-env.sh

test-qgis: qgis-env
	QT_QPA_PLATFORM=offscreen $(QGIS_VENV)/bin/python -m pytest tests/qgis -p no:cacheprovider
