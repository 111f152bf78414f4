"""A procedural river reach (the demo scene): land cover, colour, terrain and flood-season changes.

All geometry is in a local frame (x east, y north, metres, origin at the scene's lower-left
corner); :mod:`simulate` places it in a real UTM CRS. Texture exists at every scale down to the
raster cell, so frames rendered from it carry detail down to their pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

WATER, BANK, RIPRAP, DIKE, SAND, GRASS, TREE, ROAD, RUBBLE, SOIL, ROCK = range(11)
CLASS_NAMES = ["water", "bank", "riprap", "dike", "sand", "grass", "tree", "road", "rubble",
               "exposed soil", "rock"]
_BASE_RGB = np.array([
    [78, 96, 84], [150, 130, 100], [128, 124, 118], [150, 146, 138], [205, 188, 150],
    [92, 128, 64], [46, 84, 40], [88, 88, 92], [110, 96, 80], [172, 128, 84],
    [176, 172, 164]], dtype=np.float32)
_TEXTURE = np.array([6, 22, 48, 40, 14, 26, 34, 10, 42, 18, 50], dtype=np.float32)


def fractal_noise(rng: np.random.Generator, shape: tuple[int, int], cell: float,
                  scales_m: tuple[float, ...] = (80, 30, 12, 5, 2, 0.8)) -> np.ndarray:
    """Sum of bicubic-upsampled random grids at the given feature sizes (metres), unit variance."""
    h, w = shape
    out = np.zeros(shape, np.float32)
    total = 0.0
    for i, s in enumerate(scales_m):
        px = max(s / cell, 1.0)
        gh, gw = max(int(h / px) + 3, 2), max(int(w / px) + 3, 2)
        grid = rng.standard_normal((gh, gw)).astype(np.float32)
        amp = 1.0 / (1.3 ** i)
        if px <= 1.0:
            out += amp * grid[:h, :w]
        else:
            up = cv2.resize(grid, (int(gw * px), int(gh * px)), interpolation=cv2.INTER_CUBIC)
            out += amp * up[:h, :w]
        total += amp * amp
    return out / np.sqrt(total)


@dataclass
class SceneLayout:
    """Geometric parameters of the reach (metres, local frame)."""

    width_m: float
    height_m: float
    river_width: float = 150.0
    meander_amp: float = 18.0
    meander_len: float = 900.0
    seed: int = 0

    def centreline(self, y: np.ndarray) -> np.ndarray:
        """x of the river axis at northing y."""
        return self.width_m / 2 + self.meander_amp * np.sin(2 * np.pi * y / self.meander_len)

    def dike_positions(self) -> list[tuple[float, int]]:
        """(y, side) of the spur dikes; side -1 = west bank, +1 = east bank."""
        ys = np.arange(90.0, self.height_m - 60.0, 150.0)
        return [(float(y), -1 if i % 2 == 0 else 1) for i, y in enumerate(ys)]


def _disc(x: np.ndarray, y: np.ndarray, cx: float, cy: float, rx: float, ry: float) -> np.ndarray:
    return ((x - cx) / rx) ** 2 + ((y - cy) / ry) ** 2 <= 1.0


def land_cover(layout: SceneLayout, cell: float, rng: np.random.Generator,
               epoch: int = 0) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Class raster (uint8), elevation above water (float32, m) and the list of changes.

    ``epoch`` 1 applies the flood-season changes; the returned list describes them (kind and
    local bounding box) so the truth change mask can be built.
    """
    h, w = int(round(layout.height_m / cell)), int(round(layout.width_m / cell))
    y = (h - 0.5 - np.arange(h, dtype=np.float32))[:, None] * cell  # row 0 is north
    x = (np.arange(w, dtype=np.float32) + 0.5)[None, :] * cell
    wobble = fractal_noise(np.random.default_rng(layout.seed + 11), (h, w), cell, (60, 20, 6)) * 3.0
    xc = layout.centreline(y)
    half = layout.river_width / 2 + 8 * np.sin(2 * np.pi * y / 410.0)
    dist = np.abs(x - xc) - half + wobble  # >0 on land
    cls = np.full((h, w), GRASS, np.uint8)
    elev = np.clip(dist / 10.0, 0, 1) * 3.5
    trees = fractal_noise(np.random.default_rng(layout.seed + 12), (h, w), cell, (25, 9, 3)) > 0.55
    cls[(dist > 30) & trees] = TREE
    cls[(dist > 0) & (dist < 14)] = BANK
    cls[dist <= 0] = WATER
    # Riprap revetments along both banks on most of the reach.
    revet = (dist > -2) & (dist < 9) & ((y % 520) < 380)
    cls[revet] = RIPRAP
    # Road on the west side.
    road_x = xc - half - 55
    cls[np.abs(x - road_x) < 3.5 + np.zeros_like(x)] = ROAD
    # Sand bars on the inside of the bends.
    for k, yb in enumerate(np.arange(layout.meander_len / 4, layout.height_m, layout.meander_len / 2)):
        side = 1 if k % 2 == 0 else -1
        cxb = layout.centreline(np.array(yb)) - side * (layout.river_width / 2 - 22)
        cls[_disc(x, y, float(cxb), float(yb), 16, 60) & (cls == WATER)] = SAND
    changes: list[dict] = []
    for j, (yd, side) in enumerate(layout.dike_positions()):
        half_d = layout.river_width / 2 + 8 * np.sin(2 * np.pi * yd / 410.0)
        root = float(layout.centreline(np.array(yd)) + side * half_d)
        length = 42.0
        tip = root - side * length
        lo, hi = min(root, tip), max(root, tip)
        # The body reaches back into the bank so that the dike is rooted in it.
        lo, hi = (lo - 12, hi) if side < 0 else (lo, hi + 12)
        body = (x >= lo) & (x <= hi) & (np.abs(y - yd) < 4.0)
        head = _disc(x, y, tip, yd, 6.5, 6.5)
        dike = (body | head) & (np.abs(x - root) < length + 13)
        cls[dike] = DIKE
        elev[dike] = 2.5
        if epoch == 1 and j == 1:
            eroded = _disc(x, y, tip, yd, 13.0, 8.0) & (np.abs(x - tip) < 12)
            eroded &= (side * (root - x) > length - 13)
            cls[eroded & dike] = WATER
            elev[eroded & dike] = 0.0
            changes.append({"kind": "eroded spur-dike head", "x": tip, "y": yd, "r": 13.0})
    if epoch == 1:
        # Collapsed revetment section: the riprap slumps into the river as rubble and leaves a
        # scar of exposed, wet soil along 35 m of the east bank.
        yc = layout.height_m * 0.62
        xe = float(layout.centreline(np.array(yc)) + layout.river_width / 2)
        slump = _disc(x, y, xe, yc, 11.0, 18.0) & ((cls == RIPRAP) | (cls == BANK) | (cls == WATER))
        scar = slump & (x > xe - 2)
        cls[slump] = RUBBLE
        cls[scar] = SOIL
        changes.append({"kind": "collapsed revetment", "x": xe, "y": yc, "r": 18.0})
        # Deposited sand downstream of a dike.
        yd2, side2 = layout.dike_positions()[min(2, len(layout.dike_positions()) - 1)]
        xs = float(layout.centreline(np.array(yd2)) + side2 * (layout.river_width / 2 - 20))
        dep = _disc(x, y, xs, yd2 - 22, 14.0, 10.0) & (cls == WATER)
        cls[dep] = SAND
        changes.append({"kind": "deposited sand", "x": xs, "y": yd2 - 22, "r": 14.0})
        # Rockfall: blocks on the west bank slope.
        yr = layout.height_m * 0.3
        xr = float(layout.centreline(np.array(yr)) - layout.river_width / 2 - 8)
        blocks = _disc(x, y, xr, yr, 9.0, 7.0) & (fractal_noise(np.random.default_rng(layout.seed + 14),
                                                                (h, w), cell, (2.0, 0.8)) > -0.2)
        cls[blocks] = ROCK
        elev[blocks] += 0.8
        changes.append({"kind": "rockfall", "x": xr, "y": yr, "r": 9.0})
    return cls, elev.astype(np.float32), changes


def colourise(cls: np.ndarray, cell: float, rng_seed: int, gain: tuple[float, float, float] = (1, 1, 1),
              offset: float = 0.0) -> np.ndarray:
    """RGB uint8 texture for a class raster: base colour, per-class texture at every scale."""
    rng = np.random.default_rng(rng_seed)
    shape = cls.shape
    fine = fractal_noise(rng, shape, cell, (3.0, 1.0, 0.4, cell))
    broad = fractal_noise(rng, shape, cell, (60.0, 20.0, 8.0))
    ripple = fractal_noise(rng, shape, cell, (6.0, 2.0))
    base = _BASE_RGB[cls]
    amp = _TEXTURE[cls]
    tone = amp * fine + 12.0 * broad
    water = cls == WATER
    tone[water] = 10.0 * broad[water] + 4.0 * ripple[water]
    rgb = base + tone[..., None] * np.array([1.0, 0.95, 0.85], np.float32)
    rgb = rgb * np.asarray(gain, np.float32) + offset
    return np.clip(rgb, 0, 255).astype(np.uint8)
