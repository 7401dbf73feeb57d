"""Install the thermogis package bundled in the release zip, offline, for one QGIS profile.

The release zip (``make release``) carries the thermogis wheel and the wheels of the dependencies
Debian 12 does not package for its Python 3.11 in ``wheels/`` next to this file. :func:`install`
makes a venv on the interpreter QGIS embeds (``/usr/bin/python3.11`` on Debian), with
``--system-site-packages`` so that it keeps ``qgis.core`` and Debian's NumPy, SciPy, pyproj and
Matplotlib (REFERENCE.md §1.7: PEP 668, NumPy 1.24 must never be replaced), and runs
``pip install --no-index --find-links wheels/`` into it with NumPy pinned to the running version and
``opencv-python-headless<4.12`` (4.12 wheels need NumPy 2). :func:`activate` puts that venv's
site-packages on ``sys.path``; the plugin calls it whenever it loads.

Three ways to run it, all the same code:

* QGIS asks on the first start without the package (plugin.py);
* the QGIS Python console: ``from thermogis_qgis.install import install; install()``;
* a terminal: ``/usr/bin/python3 <plugins>/thermogis_qgis/install.py --profile <profile folder>``.

Standard library only: it must work where thermogis (and QGIS) cannot be imported yet.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import shutil
import site
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
WHEELS = HERE / "wheels"
VENV_NAME = "thermogis-venv"
OPENCV_PIN = "opencv-python-headless<4.12"
# Modules the wheel needs from the distribution (built against its NumPy) → Debian package.
SYSTEM_MODULES = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "pyproj": "python3-pyproj",
    "matplotlib": "python3-matplotlib",
    "click": "python3-click",
    "PIL": "python3-pil",
}
PROJ_DB = Path("/usr/share/proj/proj.db")
PROJ_PTH = "thermogis-proj-data.pth"


class InstallError(RuntimeError):
    """The installation cannot go ahead or failed; the message says what to do."""


def default_profile() -> Path:
    """The running QGIS profile's folder, else QGIS' default profile of this user."""
    try:
        from qgis.core import QgsApplication

        if QgsApplication.instance() is not None:
            return Path(QgsApplication.qgisSettingsDirPath())
    except ImportError:
        pass
    return Path.home() / ".local/share/QGIS/QGIS3/profiles/default"


def venv_dir(profile: Path | None = None) -> Path:
    """Where the package goes: ``<profile>/python/thermogis-venv``."""
    return Path(profile or default_profile()) / "python" / VENV_NAME


def site_packages(venv: Path) -> Path:
    """The venv's site-packages for the running Python version."""
    return venv / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / \
        "site-packages"


def system_python() -> Path:
    """The interpreter QGIS embeds (not ``sys.executable``, which is the qgis binary in QGIS)."""
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    for base in (sys.base_exec_prefix, sys.base_prefix, "/usr"):
        candidate = Path(base) / "bin" / f"python{version}"
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise InstallError(f"no python{version} next to QGIS' Python ({sys.base_exec_prefix}/bin) — "
                       f"install Debian's python{version}")


def bundled_wheel(wheels: Path = WHEELS) -> Path:
    """The thermogis wheel in the release zip."""
    found = sorted(wheels.glob("thermogis-*.whl"))
    if not found:
        raise InstallError(f"{wheels}: no thermogis wheel — this plugin zip is not a release zip; "
                           "install the thermogis_qgis-<version>.zip built by `make release`")
    return found[-1]


def wheel_version(wheel: Path) -> str:
    """The version part of a wheel's file name (PEP 427: name-version-...)."""
    return wheel.name.split("-")[1]


def pending(profile: Path | None = None, wheels: Path = WHEELS) -> str | None:
    """Why the bundled wheel should be installed now: ``"missing"``, ``"update"`` or None.

    ``"update"``: the profile's venv holds another version than the release zip carries (a new
    release zip was installed over an old one). None: nothing bundled, or it is installed.
    """
    found = sorted(wheels.glob("thermogis-*.whl"))
    if not found:
        return None
    have = installed_version(profile)
    if have is None:
        return None if importlib.util.find_spec("thermogis") else "missing"
    return None if have == wheel_version(found[-1]) else "update"


def missing_system_packages() -> list[str]:
    """Debian packages whose modules the running Python cannot import."""
    return [deb for mod, deb in SYSTEM_MODULES.items()
            if importlib.util.find_spec(mod) is None]


def constraints() -> list[str]:
    """Pins that keep Debian's NumPy: its running version, and an OpenCV built for NumPy 1."""
    import numpy

    return [f"numpy=={numpy.__version__}", OPENCV_PIN]


def activate(profile: Path | None = None) -> bool:
    """Put the profile's thermogis venv on ``sys.path`` (runs its .pth files); whether it exists."""
    sp = site_packages(venv_dir(profile))
    if not sp.is_dir():
        return False
    if str(sp) not in sys.path:
        site.addsitedir(str(sp))
        importlib.invalidate_caches()
    return True


def installed_version(profile: Path | None = None) -> str | None:
    """The thermogis version installed in the profile's venv, or None."""
    sp = site_packages(venv_dir(profile))
    found = sorted(sp.glob("thermogis-*.dist-info")) if sp.is_dir() else []
    return found[-1].name[len("thermogis-"):-len(".dist-info")] if found else None


def _clean_env() -> dict[str, str]:
    """The environment for the child processes, without what would redirect their Python."""
    env = {k: v for k, v in os.environ.items()
           if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP"}
           and not k.startswith("PIP_")}
    env["PYTHONNOUSERSITE"] = "1"  # a --user thermogis must not satisfy the requirement
    return env


def _run(cmd: list[str], what: str, fix: str, log: Callable[[str], None]) -> None:
    """Run one step; InstallError naming the step, the tail of its output and the fix."""
    log("$ " + " ".join(cmd))
    done = subprocess.run(cmd, capture_output=True, text=True, env=_clean_env())
    for line in done.stdout.splitlines():
        log(line)
    if done.returncode != 0:
        tail = " | ".join(done.stderr.strip().splitlines()[-3:])
        raise InstallError(f"{what} failed: {tail} — {fix}")


def install(profile: Path | None = None, wheels: Path = WHEELS,
            log: Callable[[str], None] = print) -> Path:
    """Install the bundled wheels into ``<profile>/python/thermogis-venv`` and activate it.

    Offline (``--no-index``), NumPy pinned to the running version, OpenCV below 4.12. Returns the
    venv's site-packages. :class:`InstallError` says what is missing; a venv this call created is
    removed again when the installation fails.
    """
    venv = venv_dir(profile)
    wheel = bundled_wheel(wheels)
    missing = missing_system_packages()
    if missing:
        raise InstallError(f"{wheel.name}: needs Debian's {', '.join(missing)} — run "
                           f"`sudo apt-get install {' '.join(missing)}`, then install again")
    python = system_python()
    if (venv / "pyvenv.cfg").is_file() and not _venv_matches(venv):
        log(f"thermogis: {venv} was made for another Python; making it again")
        shutil.rmtree(venv)
    created = not (venv / "pyvenv.cfg").is_file()
    log(f"thermogis: installing {wheel.name} into {venv} (offline, from {wheels})")
    try:
        if created:
            venv.parent.mkdir(parents=True, exist_ok=True)
            # No pip inside: Debian's python3-venv (ensurepip) may be missing; pip runs from the
            # bundled pip wheel (a wheel on sys.path runs as `python <wheel>/pip`, as ensurepip
            # itself does).
            _run([str(python), "-m", "venv", "--system-site-packages", "--without-pip",
                  str(venv)], f"{venv}: {python} -m venv",
                 f"check that {venv.parent} is writable", log)
        with tempfile.TemporaryDirectory() as tmp:
            pins = Path(tmp) / "constraints.txt"
            pins.write_text("\n".join(constraints()) + "\n", encoding="utf-8")
            _run([str(venv / "bin" / "python"), str(_pip_wheel(wheels)) + "/pip", "install",
                  "--isolated", "--no-index", "--find-links", str(wheels),
                  "--disable-pip-version-check", "--no-input", "--no-warn-script-location",
                  "--constraint", str(pins), "--upgrade", str(wheel)], f"{wheel.name}: pip install",
                 "the release zip lacks a wheel for this Python or NumPy: use the release zip "
                 "built for Debian 12 (make release)", log)
        sp = site_packages(venv)
        if PROJ_DB.is_file():  # Debian's pyproj in a venv does not find PROJ's data by itself
            (sp / PROJ_PTH).write_text(
                f'import os; os.environ.setdefault("PROJ_DATA", "{PROJ_DB.parent}")\n',
                encoding="utf-8")
        _run([str(venv / "bin" / "python"), "-c",
              "import numpy, cv2, laspy, thermogis, thermogis._fusion; "
              "print('thermogis', thermogis.__version__, 'numpy', numpy.__version__, "
              "'opencv', cv2.__version__)"], f"{venv}: importing the installed thermogis",
             f"delete {venv} and install again", log)
    except (InstallError, OSError) as e:
        if created:
            shutil.rmtree(venv, ignore_errors=True)
        raise e if isinstance(e, InstallError) else InstallError(f"{venv}: {e}") from e
    activate(profile)
    log(f"thermogis: installed; QGIS finds it through {sp}")
    return sp


def _venv_matches(venv: Path) -> bool:
    """Whether the venv was made by this Python's major.minor version (pyvenv.cfg's version)."""
    for line in (venv / "pyvenv.cfg").read_text(encoding="utf-8").splitlines():
        key, _, value = line.partition("=")
        if key.strip() in {"version", "version_info"}:
            return value.strip().split(".")[:2] == [str(sys.version_info.major),
                                                     str(sys.version_info.minor)]
    return False


def _pip_wheel(wheels: Path) -> Path:
    """The bundled pip wheel."""
    found = sorted(wheels.glob("pip-*.whl"))
    if not found:
        raise InstallError(f"{wheels}: no pip wheel — rebuild the release zip with `make release`")
    return found[-1]


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python3 install.py [--profile DIR]``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", type=Path, default=None,
                    help="the QGIS profile folder (default: "
                         "~/.local/share/QGIS/QGIS3/profiles/default)")
    args = ap.parse_args(argv)
    try:
        install(args.profile)
    except InstallError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
