"""Build the release zip for QGIS analysts: the plugin, the thermogis wheel and its dependencies.

Usage: ``python3 scripts/release.py [--wheel W] [--out dist]`` (``make release``); prints the zip's
path, ``dist/thermogis_qgis-<version>.zip``. Build it on Debian 12 (the target): the dependency
wheels are those pip picks for the interpreter ``--python`` (default ``/usr/bin/python3``).

* thermogis wheel: ``--wheel``, else the newest ``dist/wheels/thermogis-<version>-*.whl`` when it is
  newer than every Rust/Python source (so a rebuilt tree never ships a stale wheel), else
  ``maturin build --release`` (abi3). Refused unless it is manylinux with glibc ≤ 2.36 (Debian 12).
* dependency wheels (``scripts/release-wheels.txt``: the ones Debian 12 does not package, pinned
  to versions that run with Debian's NumPy 1.24) are downloaded once into ``dist/wheelhouse`` with
  ``pip download --no-deps --only-binary=:all:`` and reused from there (offline rebuilds).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import tomllib

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plugin_zip  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PINS = Path(__file__).resolve().parent / "release-wheels.txt"
DEBIAN12_GLIBC = (2, 36)
SOURCES = ("crates", "python", "Cargo.toml", "Cargo.lock", "pyproject.toml")


class ReleaseError(RuntimeError):
    """The release cannot be built as asked."""


def package_version(root: Path = ROOT) -> str:
    """The ``[project] version`` of pyproject.toml."""
    with (root / "pyproject.toml").open("rb") as fh:
        return tomllib.load(fh)["project"]["version"]


def check_wheel_tag(wheel: Path) -> None:
    """Refuse a wheel Debian 12's Python 3.11 on x86-64 cannot install."""
    m = re.fullmatch(r"thermogis-[^-]+-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>.+)\.whl", wheel.name)
    if not m:
        raise ReleaseError(f"{wheel}: not a thermogis wheel name")
    if m["abi"] not in {"abi3", "cp311"}:
        raise ReleaseError(f"{wheel}: ABI {m['abi']} — build abi3 (maturin build --release)")
    glibcs = [(int(a), int(b)) for a, b in re.findall(r"manylinux_(\d+)_(\d+)_x86_64", m["plat"])]
    glibcs += [(2, 17) for _ in re.findall(r"manylinux2014_x86_64", m["plat"])]
    if not glibcs:
        raise ReleaseError(f"{wheel}: platform {m['plat']} is not manylinux x86_64 — pip on "
                           "Debian refuses it; build with maturin's default manylinux check")
    if min(glibcs) > DEBIAN12_GLIBC:
        raise ReleaseError(f"{wheel}: needs glibc {'.'.join(map(str, min(glibcs)))}, Debian 12 "
                           "has 2.36 — build on Debian 12 or pass --compatibility manylinux_2_36")


def newest_source(root: Path = ROOT) -> float:
    """The newest modification time of the sources that go into the wheel."""
    times = [0.0]
    for name in SOURCES:
        path = root / name
        files = [path] if path.is_file() else [
            p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts
            and p.suffix in {".rs", ".toml", ".py", ".pyi", ".typed"}]
        times += [p.stat().st_mtime for p in files]
    return max(times)


def thermogis_wheel(given: Path | None, wheels: Path, python: str, root: Path = ROOT) -> Path:
    """The wheel to ship: given, reused when fresh, else built."""
    if given is not None:
        wheel = given
    else:
        found = sorted(wheels.glob(f"thermogis-{package_version(root)}-*.whl"),
                       key=lambda p: p.stat().st_mtime)
        if found and found[-1].stat().st_mtime >= newest_source(root):
            wheel = found[-1]
            print(f"release: reusing {wheel}", file=sys.stderr)
        else:
            for old in found:
                old.unlink()
            # stdout carries only the zip's path (scripts and tests read it): tools log to stderr
            subprocess.run(["maturin", "build", "--release", "--quiet", "-o", str(wheels),
                            "-i", python], cwd=root, check=True, stdout=sys.stderr)
            wheel = sorted(wheels.glob(f"thermogis-{package_version(root)}-*.whl"),
                           key=lambda p: p.stat().st_mtime)[-1]
    if not wheel.is_file():
        raise ReleaseError(f"{wheel}: no such wheel")
    check_wheel_tag(wheel)
    return wheel


def pinned() -> list[str]:
    """The requirement lines of release-wheels.txt."""
    lines = (ln.split("#")[0].strip() for ln in PINS.read_text(encoding="utf-8").splitlines())
    return [ln for ln in lines if ln]


def _have(wheelhouse: Path, requirement: str) -> Path | None:
    name, version = requirement.split("==")
    norm = re.sub(r"[-_.]+", "_", name).lower()
    for wheel in wheelhouse.glob("*.whl"):
        dist, ver = wheel.name.split("-")[:2]
        if re.sub(r"[-_.]+", "_", dist).lower() == norm and ver == version:
            return wheel
    return None


def dependency_wheels(wheelhouse: Path, python: str) -> list[Path]:
    """The pinned dependency wheels, downloaded into the wheelhouse when missing."""
    wheelhouse.mkdir(parents=True, exist_ok=True)
    missing = [req for req in pinned() if _have(wheelhouse, req) is None]
    if missing:
        subprocess.run([python, "-m", "pip", "download", "--no-deps", "--only-binary=:all:",
                        "--disable-pip-version-check", "-d", str(wheelhouse), *missing],
                       check=True, stdout=sys.stderr)
    found = [_have(wheelhouse, req) for req in pinned()]
    if None in found:
        raise ReleaseError(f"{wheelhouse}: pip did not fetch every wheel of {PINS.name}")
    return [w for w in found if w is not None]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wheel", type=Path, default=None, help="a built thermogis wheel to ship")
    ap.add_argument("--out", type=Path, default=ROOT / "dist")
    ap.add_argument("--wheels", type=Path, default=ROOT / "dist" / "wheels",
                    help="where built thermogis wheels are kept (and reused)")
    ap.add_argument("--wheelhouse", type=Path, default=ROOT / "dist" / "wheelhouse")
    ap.add_argument("--python", default="/usr/bin/python3",
                    help="the target interpreter (Debian 12's Python 3.11)")
    ap.add_argument("--src", type=Path, default=ROOT / "qgis_plugin" / "thermogis_qgis")
    args = ap.parse_args(argv)
    try:
        wheels = [thermogis_wheel(args.wheel, args.wheels, args.python),
                  *dependency_wheels(args.wheelhouse, args.python)]
    except (ReleaseError, subprocess.CalledProcessError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    zip_path = plugin_zip.build(args.src, args.out, wheels)
    size = zip_path.stat().st_size / 2**20
    print(f"release: {len(wheels)} wheels, {size:.1f} MiB", file=sys.stderr)
    print(zip_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
