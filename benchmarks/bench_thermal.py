"""Thermal decoding benchmark and long fuzz run.

    python benchmarks/bench_thermal.py            # decode speed of 640×512 R-JPEGs, one core
    python benchmarks/bench_thermal.py --fuzz 10000

Speed target (issue 4): ≥ 30 images/s on one core for 640×512 FLIR-format R-JPEGs (the DJI
Zenmuse XT2/XTR samples; the radiometric chain of every pixel included). The fuzz run
truncates and flips bytes of real samples and requires every outcome to be a ThermalImage or a
ThermogisError naming the file.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
DATA = Path(os.environ.get("THERMOGIS_TEST_DATA") or ROOT.parent / "shared" / "data") / "thermal"

from thermogis.errors import ThermogisError  # noqa: E402
from thermogis.thermal import read_thermal  # noqa: E402

SPEED_FILES = ["thermal-parser/DJI_XT2.jpg", "thermal-parser/DJI_XTR.jpg"]
FUZZ_FILES = ["flir-e40bx/test_image.jpg", "thermal-parser/FLIR_AX8.jpg",
              "thermal-parser/FLIR.jpg", "flir-tools/images/IR_moving_car.jpg",
              "flir-tools/images/200_deg_neutral.jpg", "flir-tools/images/Termografia.jpg",
              "thermal-parser/DJI_XT2.jpg", "flir-sc660/IR_2412.jpg",
              "thermal-parser/M3T/DJI_0001_R.JPG", "thermal-parser/M2EA/DJI_0001_R.JPG"]


def speed(seconds: float = 5.0) -> float:
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:
        pass
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    paths = [DATA / f for f in SPEED_FILES]
    for p in paths:
        assert read_thermal(p).celsius.shape == (512, 640)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for p in paths:
            read_thermal(p)
            n += 1
    rate = n / (time.perf_counter() - t0)
    print(f"decode 640×512 FLIR R-JPEG (read + metadata + radiometric chain), one core: "
          f"{rate:.1f} images/s ({1000 / rate:.1f} ms each; target ≥ 30)")
    return rate


def mutate(data: bytes, rng: random.Random) -> bytes:
    end = data.find(b"\xff\xda")
    end = len(data) if end < 0 else end + 2
    if rng.random() < 0.3:
        return data[:rng.randrange(0, min(len(data), int(end * 1.02)))]
    b = bytearray(data)
    for _ in range(rng.randint(1, 16)):
        b[rng.randrange(end)] ^= rng.randint(1, 255)
    return bytes(b)


def fuzz(cases: int, seed: int = 4) -> int:
    rng = random.Random(seed)
    blobs = {f: (DATA / f).read_bytes() for f in FUZZ_FILES}
    errors = ok = 0
    bad = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d) / "case.jpg"
        for i in range(cases):
            name = rng.choice(FUZZ_FILES)
            tmp.write_bytes(mutate(blobs[name], rng))
            try:
                im = read_thermal(tmp)
                assert im.celsius.ndim == 2 and im.celsius.dtype == np.float32
                ok += 1
            except ThermogisError as e:
                assert str(tmp) in str(e)
                errors += 1
            except Exception as e:  # noqa: BLE001 - this is what the fuzz run looks for
                bad.append((i, name, repr(e)))
    dt = time.perf_counter() - t0
    print(f"fuzz: {cases} cases in {dt:.0f} s: {ok} decoded, {errors} ThermogisError, "
          f"{len(bad)} crashes")
    for b in bad[:20]:
        print("  crash:", *b)
    return len(bad)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fuzz", type=int, default=0, help="number of fuzz cases")
    ap.add_argument("--seconds", type=float, default=5.0)
    a = ap.parse_args()
    if a.fuzz:
        return 1 if fuzz(a.fuzz) else 0
    return 0 if speed(a.seconds) >= 30 else 1


if __name__ == "__main__":
    raise SystemExit(main())
