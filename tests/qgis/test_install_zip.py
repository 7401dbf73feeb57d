"""The plugin zip as a user installs it: unpacked into a plugin folder, loaded by qgis.utils."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile

import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
import qgis.utils  # noqa: E402
from qgis.core import QgsApplication  # noqa: E402

import conftest  # noqa: E402


def test_zip_installs_and_registers_the_provider(tmp_path, monkeypatch):
    out = subprocess.run([sys.executable, str(conftest.ROOT / "scripts" / "plugin_zip.py"),
                          "--out", str(tmp_path / "dist")],
                         capture_output=True, text=True, check=True).stdout.strip()
    plugins = tmp_path / "profile" / "python" / "plugins"
    with zipfile.ZipFile(out) as zf:
        zf.extractall(plugins)
    # Import the installed copy, not the repository's.
    cached = {k: v for k, v in sys.modules.items() if k.split(".")[0] == "thermogis_qgis"}
    for k in cached:
        monkeypatch.delitem(sys.modules, k)
    monkeypatch.syspath_prepend(str(plugins))
    monkeypatch.setattr(qgis.utils, "plugin_paths", [str(plugins)])
    qgis.utils.updateAvailablePlugins()
    assert "thermogis_qgis" in qgis.utils.available_plugins
    meta = qgis.utils.plugins_metadata_parser["thermogis_qgis"]
    assert meta.get("general", "hasProcessingProvider") == "yes"
    registry = QgsApplication.processingRegistry()
    registry.removeProvider(conftest.PROVIDER)
    try:
        assert qgis.utils.loadPlugin("thermogis_qgis")
        assert sys.modules["thermogis_qgis"].__file__.startswith(str(plugins))
        # The qgis_process route (hasProcessingProvider=yes): initProcessing only.
        assert qgis.utils.startProcessingPlugin("thermogis_qgis")
        provider = registry.providerById("thermogis")
        assert provider is qgis.utils.plugins["thermogis_qgis"].provider
        assert {a.name() for a in provider.algorithms()} >= {"fuse", "exportept", "demosurvey"}
        assert qgis.utils.unloadPlugin("thermogis_qgis")
        assert registry.providerById("thermogis") is None
    finally:
        for k in [k for k in sys.modules if k.split(".")[0] == "thermogis_qgis"]:
            del sys.modules[k]
        sys.modules.update(cached)
        conftest.register_provider()


# --- The analyst's route: release zip → fresh profile → installer → algorithm (issue 20, item 3).
# Debian's /usr/bin/qgis_process wrapper passes /etc/default/qgis' QGIS_OPTS (--noversioncheck, an
# option of the desktop only) and qgis_process refuses it: run the binary itself.
QGIS_PROCESS = "/usr/bin/qgis_process.bin"
SYSTEM_PYTHON = "/usr/bin/python3"
AUTZEN_POINTS = 110_000  # autzen_trim.laz (shared data README; LAS header's point count)


def _release_zip(tmp_path):
    """The release zip from this tree's plugin; wheels reused from dist/ (see docs/qgis.md)."""
    done = subprocess.run([sys.executable, str(conftest.ROOT / "scripts" / "release.py"),
                           "--out", str(tmp_path / "dist")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def _clean_env(tmp_path):
    """A user with nothing set up: no PYTHONPATH, no venv, an empty HOME; only the profile."""
    (tmp_path / "home").mkdir(exist_ok=True)
    (tmp_path / "run").mkdir(mode=0o700, exist_ok=True)
    return {"HOME": str(tmp_path / "home"), "PATH": "/usr/bin:/bin", "LANG": "C.UTF-8",
            "QT_QPA_PLATFORM": "offscreen", "XDG_RUNTIME_DIR": str(tmp_path / "run"),
            "QGIS_CUSTOM_CONFIG_PATH": str(tmp_path / "config")}


def _qgis_process(env, *args):
    done = subprocess.run([QGIS_PROCESS, *args], env=env, capture_output=True, text=True,
                          timeout=300)
    return done.returncode, done.stdout, done.stdout + done.stderr


INSTALL_FROM_CONSOLE = """
import sys
from qgis.core import QgsApplication
QgsApplication.setPrefixPath("/usr", True)
app = QgsApplication([], False)
app.initQgis()
sys.path.insert(0, sys.argv[1])
from thermogis_qgis.install import install
print("SITE", install())
import thermogis
print("IMPORTED", thermogis.__file__)
"""


def test_release_zip_installs_on_a_fresh_profile_and_runs_cloud_info(tmp_path, shared_data):
    las = shared_data / "las" / "autzen_trim.laz"
    env = _clean_env(tmp_path)
    profile = tmp_path / "config" / "profiles" / "default"
    plugins = profile / "python" / "plugins"
    with zipfile.ZipFile(_release_zip(tmp_path)) as zf:
        names = zf.namelist()
        zf.extractall(plugins)  # what Install from ZIP does
    assert "thermogis_qgis/INSTALL.md" in names
    assert [n for n in names if n.startswith("thermogis_qgis/wheels/thermogis-")]
    (profile / "QGIS").mkdir(parents=True)
    (profile / "QGIS" / "QGIS3.ini").write_text("[PythonPlugins]\nthermogis_qgis=true\n")
    # No other path to thermogis in this environment.
    probe = subprocess.run([SYSTEM_PYTHON, "-c", "import thermogis"], env=env,
                           capture_output=True, text=True)
    assert probe.returncode != 0 and "No module named 'thermogis'" in probe.stderr

    # Before the install: the provider loads, the algorithm says how to install.
    rc, _, out = _qgis_process(env, "run", "thermogis:cloudinfo", "--", f"INPUT={las}")
    assert rc != 0
    assert "thermogis is not installed for this QGIS profile" in out, out
    assert f"{plugins / 'thermogis_qgis' / 'install.py'} --profile {profile}" in out, out

    # The installer, from a QGIS Python (the console route): profile found through QGIS.
    done = subprocess.run([SYSTEM_PYTHON, "-c", INSTALL_FROM_CONSOLE, str(plugins)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    site = profile / "python" / "thermogis-venv" / "lib" / "python3.11" / "site-packages"
    assert f"SITE {site}" in done.stdout
    assert f"IMPORTED {site / 'thermogis' / '__init__.py'}" in done.stdout
    # Debian's NumPy kept: none installed into the venv, the venv imports the system's.
    assert not list(site.glob("numpy*"))
    versions = [subprocess.run([py, "-c", "import numpy; print(numpy.__version__)"], env=env,
                               capture_output=True, text=True, check=True).stdout
                for py in (SYSTEM_PYTHON, str(site.parents[2] / "bin" / "python"))]
    assert versions[0] == versions[1]
    assert [p.name for p in site.glob("opencv_python_headless-4.11.*.dist-info")]

    # The terminal route over the existing venv (what a new release zip does): reinstalls in place.
    again = subprocess.run([SYSTEM_PYTHON, str(plugins / "thermogis_qgis" / "install.py"),
                            "--profile", str(profile)], env=env, capture_output=True, text=True,
                           timeout=600)
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"thermogis: installed; QGIS finds it through {site}" in again.stdout

    # A new QGIS process on that profile finds the package through the plugin alone.
    rc, stdout, out = _qgis_process(env, "run", "thermogis:cloudinfo", "--json", "--",
                                    f"INPUT={las}")
    assert rc == 0, out
    results = json.loads(stdout)["results"]
    assert results["POINTS"] == AUTZEN_POINTS
    assert "X" in results["DIMENSIONS"].split(",")


def _plugin_module(name):
    import importlib

    return importlib.import_module(f"thermogis_qgis.{name}")


def test_install_hint_gives_the_pins_the_real_interpreter_and_a_doc_in_the_zip(monkeypatch):
    # Inside QGIS sys.executable is the qgis binary, not a Python that can make the venv.
    monkeypatch.setattr(sys, "executable", "/usr/bin/qgis")
    guard = _plugin_module("processing_provider.guard")
    install = _plugin_module("install")
    import numpy

    hint = guard.install_hint()
    assert f"numpy=={numpy.__version__}" in hint
    assert "opencv-python-headless<4.12" in hint
    assert f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor} -m venv " \
           "--system-site-packages" in hint
    assert "/usr/bin/qgis" not in hint
    assert "docs/qgis.md" not in hint
    # The document it names ships in the zip (every file of the plugin folder does).
    doc = install.HERE / "INSTALL.md"
    assert str(doc) in hint and doc.is_file()


def test_installer_names_the_missing_debian_packages(tmp_path, monkeypatch):
    install = _plugin_module("install")
    wheels = tmp_path / "wheels"
    wheels.mkdir()
    (wheels / "thermogis-0.1.0-cp39-abi3-manylinux_2_34_x86_64.whl").write_bytes(b"")
    real = install.importlib.util.find_spec
    monkeypatch.setattr(install.importlib.util, "find_spec",
                        lambda name: None if name in {"scipy", "PIL"} else real(name))
    with pytest.raises(install.InstallError,
                       match=r"needs Debian's python3-scipy, python3-pil — run "
                             r"`sudo apt-get install python3-scipy python3-pil`"):
        install.install(tmp_path / "profile", wheels=wheels, log=lambda _: None)
    assert not (tmp_path / "profile").exists()


def test_installer_refuses_a_plugin_zip_without_wheels(tmp_path):
    install = _plugin_module("install")
    (tmp_path / "wheels").mkdir()
    with pytest.raises(install.InstallError, match="no thermogis wheel — this plugin zip is not a release zip; install the "
                       r"thermogis_qgis-<version>.zip built by `make release`"):
        install.install(tmp_path / "profile", wheels=tmp_path / "wheels", log=lambda _: None)


def test_failed_offline_install_leaves_no_venv(tmp_path):
    # The thermogis wheel without its dependency wheels: pip cannot resolve laspy offline.
    install = _plugin_module("install")
    wheels = tmp_path / "wheels"
    with zipfile.ZipFile(_release_zip(tmp_path)) as zf:
        for name in zf.namelist():
            if name.startswith(("thermogis_qgis/wheels/thermogis-", "thermogis_qgis/wheels/pip-")):
                wheels.mkdir(exist_ok=True)
                (wheels / name.rsplit("/", 1)[1]).write_bytes(zf.read(name))
    assert len(list(wheels.glob("*.whl"))) == 2
    profile = tmp_path / "profile"
    # A venv of another Python (Debian moved on) is made again, not reused.
    install.venv_dir(profile).mkdir(parents=True)
    (install.venv_dir(profile) / "pyvenv.cfg").write_text("home = /usr/bin\nversion = 3.9.2\n")
    with pytest.raises(install.InstallError, match=r"pip install failed: .*No matching distribution found for laspy.* — "
                       "the release zip lacks a wheel"):
        install.install(profile, wheels=wheels, log=lambda _: None)
    assert not install.venv_dir(profile).exists()
    assert not install.activate(profile)


FIRST_START_DESKTOP = """
import sys
from qgis.core import QgsApplication, QgsMessageLog
QgsApplication.setPrefixPath("/usr", True)
app = QgsApplication([], True)
app.initQgis()
from qgis.PyQt.QtWidgets import QMessageBox
from qgis.gui import QgsMessageBar
import qgis.utils

class Iface:  # the two things the plugin asks of the desktop
    bar = QgsMessageBar()
    def mainWindow(self):
        return None
    def messageBar(self):
        return self.bar

answers = [QMessageBox.No, QMessageBox.Yes]
asked = []
def question(parent, title, text, *args):
    asked.append(text)
    return answers[len(asked) - 1]
QMessageBox.question = question
logged = []
QgsApplication.messageLog().messageReceived.connect(lambda msg, tag, level: logged.append(msg))

sys.path.insert(0, sys.argv[1])
qgis.utils.plugin_paths = [sys.argv[1]]
qgis.utils.iface = Iface()
qgis.utils.updateAvailablePlugins()
assert qgis.utils.loadPlugin("thermogis_qgis") and qgis.utils.startPlugin("thermogis_qgis")
app.processEvents()  # the offer comes once the main window is up: the user says No
from thermogis_qgis import install
print("ASKED", len(asked), "VENV_AFTER_NO", install.venv_dir().exists())
print("LOGGED_HINT", any("thermogis is not installed for this QGIS profile" in m for m in logged))
print("YES_RESULT", qgis.utils.plugins["thermogis_qgis"].offer_install())
import thermogis
print("IMPORTED", thermogis.__file__)
print("PROVIDER", QgsApplication.processingRegistry().providerById("thermogis").longName())
print("BAR", Iface.bar.currentItem().text())
"""


def test_first_start_offers_the_install_and_yes_installs_it(tmp_path):
    env = _clean_env(tmp_path)
    profile = tmp_path / "config" / "profiles" / "default"
    plugins = profile / "python" / "plugins"
    with zipfile.ZipFile(_release_zip(tmp_path)) as zf:
        zf.extractall(plugins)
    done = subprocess.run([SYSTEM_PYTHON, "-c", FIRST_START_DESKTOP, str(plugins)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    site = profile / "python" / "thermogis-venv" / "lib" / "python3.11" / "site-packages"
    out = done.stdout
    assert "ASKED 1 VENV_AFTER_NO False" in out, out  # declined: nothing written
    assert "LOGGED_HINT True" in out
    assert "YES_RESULT True" in out, done.stderr
    assert f"IMPORTED {site / 'thermogis' / '__init__.py'}" in out
    assert "PROVIDER Thermogis 0.1.0" in out
    assert f"BAR thermogis 0.1.0 installed in {site.parents[2]}" in out


def test_new_release_zip_over_an_old_install_is_offered_as_update(tmp_path, monkeypatch):
    install = _plugin_module("install")
    wheels = tmp_path / "wheels"
    wheels.mkdir()
    profile = tmp_path / "profile"
    assert install.pending(profile, wheels) is None  # no wheels: nothing to offer
    (wheels / "thermogis-0.2.0-cp39-abi3-manylinux_2_34_x86_64.whl").write_bytes(b"")
    assert install.pending(profile, wheels) is None  # thermogis importable from elsewhere
    real = install.importlib.util.find_spec
    monkeypatch.setattr(install.importlib.util, "find_spec",
                        lambda name: None if name == "thermogis" else real(name))
    assert install.pending(profile, wheels) == "missing"
    site = install.site_packages(install.venv_dir(profile))
    (site / "thermogis-0.1.0.dist-info").mkdir(parents=True)
    assert install.installed_version(profile) == "0.1.0"
    assert install.pending(profile, wheels) == "update"
    (site / "thermogis-0.1.0.dist-info").rename(site / "thermogis-0.2.0.dist-info")
    assert install.pending(profile, wheels) is None


def test_terminal_installer_error_is_one_line(tmp_path):
    # The repository's plugin folder carries no wheels (only the release zip does).
    done = subprocess.run([SYSTEM_PYTHON, str(conftest.ROOT / "qgis_plugin" / "thermogis_qgis" /
                                              "install.py"), "--profile", str(tmp_path / "p")],
                          env=_clean_env(tmp_path), capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert "wheels: no thermogis wheel — this plugin zip is not a release zip" in lines[0]
    assert not (tmp_path / "p").exists()
