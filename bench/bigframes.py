"""Surveys at real frame sizes for the speed benchmarks: a simulated survey (0.8 MP frames, which
the simulator renders quickly) upsampled to 5 or 20 MP, each JPEG keeping the original file's
EXIF and XMP segments byte for byte, so the reader sees what a DJI file carries (the camera model
is fitted to the image size by the reader, as for any resized frame).

Usage as a module: ``big_survey(folder, megapixels, n_strips, frames_per_strip)`` returns the
folder holding ``before/``, ``after/`` and ``truth/``; a folder already made is reused.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np

FULL_W, FULL_H = 5280, 3956   # M3E wide camera


def app_segments(jpeg: bytes) -> list[bytes]:
    """The APP1..APP15 segments (EXIF, XMP, DJI's own) of a JPEG, in file order."""
    out, i = [], 2
    while i + 4 <= len(jpeg) and jpeg[i] == 0xFF:
        marker = jpeg[i + 1]
        if marker == 0xDA:   # start of scan: no more metadata
            break
        length = int.from_bytes(jpeg[i + 2:i + 4], "big")
        if 0xE1 <= marker <= 0xEF:
            out.append(jpeg[i:i + 2 + length])
        i += 2 + length
    return out


def with_segments(encoded: bytes, segments: list[bytes]) -> bytes:
    """``encoded`` (a JPEG from OpenCV: SOI, APP0 JFIF, ...) with ``segments`` after its APP0."""
    assert encoded[:2] == b"\xff\xd8"
    i = 2
    if encoded[2:4] == b"\xff\xe0":
        i = 4 + int.from_bytes(encoded[4:6], "big")
    return encoded[:i] + b"".join(segments) + encoded[i:]


def upsample_jpeg(src: Path, dst: Path, width: int, height: int, quality: int = 92) -> None:
    """``src`` resized to ``width`` x ``height`` (cubic), its metadata segments kept."""
    raw = src.read_bytes()
    img = cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_COLOR)
    big = cv2.resize(img, (width, height), interpolation=cv2.INTER_CUBIC)
    ok, enc = cv2.imencode(".jpg", big, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    dst.write_bytes(with_segments(enc.tobytes(), app_segments(raw)))


def big_survey(folder: str | Path, megapixels: float, n_strips: int = 5, frames_per_strip: int = 7,
               seed: int = 7) -> Path:
    """A before/after survey pair with frames of about ``megapixels`` (M3E aspect ratio)."""
    from waterway_gui.core.sim.simulate import SimConfig, simulate

    folder = Path(folder)
    done = folder / "made.json"
    key = {"mp": megapixels, "strips": n_strips, "frames": frames_per_strip, "seed": seed}
    if done.exists() and json.loads(done.read_text()) == key:
        return folder
    shutil.rmtree(folder, ignore_errors=True)
    small = folder / "small"
    simulate(small, SimConfig(seed=seed, n_strips=n_strips, frames_per_strip=frames_per_strip, scale=0.2))
    s = (megapixels * 1e6 / (FULL_W * FULL_H)) ** 0.5
    w, h = int(round(FULL_W * s)), int(round(FULL_H * s))
    for epoch in ("before", "after"):
        (folder / epoch).mkdir(parents=True)
        for src in sorted((small / epoch).iterdir()):
            if src.suffix.lower() in (".jpg", ".jpeg"):
                upsample_jpeg(src, folder / epoch / src.name, w, h)
            else:
                shutil.copy2(src, folder / epoch / src.name)
    shutil.copytree(small / "truth", folder / "truth")
    shutil.rmtree(small)
    done.write_text(json.dumps(key))
    return folder
