"""A procedural river reach (the demo scene): land cover, colour, terrain and flood-season changes.

All geometry is in a local frame (x east, y north, metres, origin at the scene's lower-left
corner); :mod:`simulate` places it in a real UTM CRS. Texture exists at every scale down to the
raster cell, so frames rendered from it carry detail down to their pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WATER, BANK, RIPRAP, DIKE, SAND, GRASS, TREE, ROAD, RUBBLE, SOIL, ROCK = range(11)
CLASS_NAMES = ["water", "bank", "riprap", "dike", "sand", "grass", "tree", "road", "rubble",
               "exposed soil", "rock"]
_BASE_RGB = np.array([
    [78, 96, 84], [150, 130, 100], [128, 124, 118], [150, 146, 138], [205, 188, 150],
    [92, 128, 64], [46, 84, 40], [88, 88, 92], [110, 96, 80], [172, 128, 84],
    [176, 172, 164]], dtype=np.float32)
_TEXTURE = np.array([6, 22, 48, 40, 14, 26, 34, 10, 42, 18, 50], dtype=np.float32)


_CUBIC_A = np.float32(-0.75)


def _cubic_coefficients(x: np.ndarray) -> np.ndarray:
    """OpenCV's bicubic weights (a = -0.75) of the four taps around each fractional offset."""
    a, x = _CUBIC_A, x.astype(np.float32)
    c0 = ((a * (x + 1) - 5 * a) * (x + 1) + 8 * a) * (x + 1) - 4 * a
    c1 = ((a + 2) * x - (a + 3)) * x * x + 1
    c2 = ((a + 2) * (1 - x) - (a + 3)) * (1 - x) * (1 - x) + 1
    return np.stack([c0, c1, c2, np.float32(1) - c0 - c1 - c2], -1).astype(np.float32)


def _cubic_taps(n_out: int, n_src: int, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Source indices (edge replicated) and weights of output samples ``idx`` of a bicubic
    resize from ``n_src`` to ``n_out`` samples, pixel centres aligned as ``cv2.resize`` does."""
    f = ((idx + 0.5) * (n_src / n_out) - 0.5).astype(np.float32)
    s = np.floor(f).astype(np.int64)
    return np.clip(s[:, None] + np.arange(-1, 3)[None], 0, n_src - 1), _cubic_coefficients(f - s)


class _CubicRows:
    """Rows of ``cv2.resize(grid, (out_w, out_h), INTER_CUBIC)[:, :width]`` computed on demand
    (within 3e-5 of OpenCV's: the same weights, summed in another order)."""

    def __init__(self, grid: np.ndarray, out_w: int, out_h: int, width: int) -> None:
        self.grid, self.out_h = grid, out_h
        self.xo, self.xc = _cubic_taps(out_w, grid.shape[1], np.arange(width))

    def rows(self, r0: int, r1: int) -> np.ndarray:
        yo, yc = _cubic_taps(self.out_h, self.grid.shape[0], np.arange(r0, r1))
        src = np.unique(yo)
        g = self.grid[src]
        across = sum(g[:, self.xo[:, k]] * self.xc[:, k] for k in range(4))
        at = np.searchsorted(src, yo)
        return sum(across[at[:, k]] * yc[:, k, None] for k in range(4))


class _WhiteRows:
    """Rows of a standard normal grid drawn at once from ``rng`` (float32), regenerated on
    demand: the generator's state is kept every ``CHUNK`` rows, so no row block needs the whole
    grid in memory and the values are those of one draw of the full grid."""

    CHUNK = 256

    def __init__(self, rng: np.random.Generator, height: int, width: int) -> None:
        self.width, self.kind = width, type(rng.bit_generator)
        self.states = []
        for r in range(0, height, self.CHUNK):
            self.states.append(rng.bit_generator.state)
            rng.standard_normal(min(self.CHUNK, height - r) * width)

    def rows(self, r0: int, r1: int, width: int) -> np.ndarray:
        k = r0 // self.CHUNK
        gen = np.random.Generator(self.kind())
        gen.bit_generator.state = self.states[k]
        skip = (r0 - k * self.CHUNK) * self.width
        if skip:
            gen.standard_normal(skip)
        draw = gen.standard_normal((r1 - r0) * self.width).astype(np.float32)
        return draw.reshape(r1 - r0, self.width)[:, :width]


class FractalNoise:
    """Sum of bicubic-upsampled random grids at the given feature sizes (metres), unit
    variance, read by row blocks: the memory of a block, not of the scene. The generator is
    consumed as one draw of every grid in turn would, so a caller's later draws are unchanged."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, int], cell: float,
                 scales_m: tuple[float, ...] = (80, 30, 12, 5, 2, 0.8)) -> None:
        h, w = shape
        self.shape = shape
        self.parts: list[tuple[float, _CubicRows | _WhiteRows]] = []
        total = 0.0
        for i, s in enumerate(scales_m):
            px = max(s / cell, 1.0)
            gh, gw = max(int(h / px) + 3, 2), max(int(w / px) + 3, 2)
            amp = 1.0 / (1.3 ** i)
            if px <= 1.0:
                self.parts.append((amp, _WhiteRows(rng, gh, gw)))
            else:
                grid = rng.standard_normal((gh, gw)).astype(np.float32)
                self.parts.append((amp, _CubicRows(grid, int(gw * px), int(gh * px), w)))
            total += amp * amp
        self.norm = np.sqrt(total)

    def rows(self, r0: int, r1: int) -> np.ndarray:
        """Rows r0..r1 of the noise."""
        out = np.zeros((r1 - r0, self.shape[1]), np.float32)
        for amp, part in self.parts:
            block = part.rows(r0, r1, self.shape[1]) if isinstance(part, _WhiteRows) else part.rows(r0, r1)
            out += amp * block
        return out / self.norm


def fractal_noise(rng: np.random.Generator, shape: tuple[int, int], cell: float,
                  scales_m: tuple[float, ...] = (80, 30, 12, 5, 2, 0.8)) -> np.ndarray:
    """Sum of bicubic-upsampled random grids at the given feature sizes (metres), unit variance."""
    return FractalNoise(rng, shape, cell, scales_m).rows(0, shape[0])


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


class LandCover:
    """The reach's classes (uint8) and elevation above water (float32, m) by row blocks, and
    the list of its changes. ``epoch`` 1 applies the flood-season changes; the list describes
    them (kind and local centre and radius) so the truth change mask can be built."""

    def __init__(self, layout: SceneLayout, cell: float, epoch: int = 0) -> None:
        self.layout, self.cell, self.epoch = layout, cell, epoch
        self.shape = (int(round(layout.height_m / cell)), int(round(layout.width_m / cell)))
        seed = layout.seed
        self.wobble = FractalNoise(np.random.default_rng(seed + 11), self.shape, cell, (60, 20, 6))
        self.trees = FractalNoise(np.random.default_rng(seed + 12), self.shape, cell, (25, 9, 3))
        self.blocks = (FractalNoise(np.random.default_rng(seed + 14), self.shape, cell, (2.0, 0.8))
                       if epoch == 1 else None)
        self.changes = self._changes()

    def _dikes(self) -> list[tuple[int, float, int, float, float, float, float]]:
        """(index, y, side, root, tip, lo, hi) of each spur dike's body."""
        lay, out = self.layout, []
        for j, (yd, side) in enumerate(lay.dike_positions()):
            half_d = lay.river_width / 2 + 8 * np.sin(2 * np.pi * yd / 410.0)
            root = float(lay.centreline(np.array(yd)) + side * half_d)
            tip = root - side * 42.0
            lo, hi = min(root, tip), max(root, tip)
            # The body reaches back into the bank so that the dike is rooted in it.
            lo, hi = (lo - 12, hi) if side < 0 else (lo, hi + 12)
            out.append((j, yd, side, root, tip, lo, hi))
        return out

    def _sites(self) -> dict[str, tuple[float, float]]:
        """Local centres of the collapsed revetment, the sand deposit and the rockfall."""
        lay = self.layout
        yc = lay.height_m * 0.62
        xe = float(lay.centreline(np.array(yc)) + lay.river_width / 2)
        yd2, side2 = lay.dike_positions()[min(2, len(lay.dike_positions()) - 1)]
        xs = float(lay.centreline(np.array(yd2)) + side2 * (lay.river_width / 2 - 20))
        yr = lay.height_m * 0.3
        xr = float(lay.centreline(np.array(yr)) - lay.river_width / 2 - 8)
        return {"slump": (xe, yc), "deposit": (xs, yd2 - 22), "rockfall": (xr, yr)}

    def _changes(self) -> list[dict]:
        if self.epoch != 1:
            return []
        tip, yd = next((d[4], d[1]) for d in self._dikes() if d[0] == 1)
        sites = self._sites()
        return [{"kind": "eroded spur-dike head", "x": tip, "y": yd, "r": 13.0},
                {"kind": "collapsed revetment", "x": sites["slump"][0], "y": sites["slump"][1], "r": 18.0},
                {"kind": "deposited sand", "x": sites["deposit"][0], "y": sites["deposit"][1], "r": 14.0},
                {"kind": "rockfall", "x": sites["rockfall"][0], "y": sites["rockfall"][1], "r": 9.0}]

    def rows(self, r0: int, r1: int) -> tuple[np.ndarray, np.ndarray]:
        """Classes and elevation of rows r0..r1 (row 0 is north)."""
        layout, cell = self.layout, self.cell
        h, w = self.shape
        y = (h - 0.5 - np.arange(r0, r1, dtype=np.float32))[:, None] * cell
        x = (np.arange(w, dtype=np.float32) + 0.5)[None, :] * cell
        wobble = self.wobble.rows(r0, r1) * 3.0
        xc = layout.centreline(y)
        half = layout.river_width / 2 + 8 * np.sin(2 * np.pi * y / 410.0)
        dist = np.abs(x - xc) - half + wobble  # >0 on land
        cls = np.full((r1 - r0, w), GRASS, np.uint8)
        elev = np.clip(dist / 10.0, 0, 1) * 3.5
        trees = self.trees.rows(r0, r1) > 0.55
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
        for j, yd, side, root, tip, lo, hi in self._dikes():
            body = (x >= lo) & (x <= hi) & (np.abs(y - yd) < 4.0)
            head = _disc(x, y, tip, yd, 6.5, 6.5)
            dike = (body | head) & (np.abs(x - root) < 42.0 + 13)
            cls[dike] = DIKE
            elev[dike] = 2.5
            if self.epoch == 1 and j == 1:
                eroded = _disc(x, y, tip, yd, 13.0, 8.0) & (np.abs(x - tip) < 12)
                eroded &= (side * (root - x) > 42.0 - 13)
                cls[eroded & dike] = WATER
                elev[eroded & dike] = 0.0
        if self.epoch == 1:
            sites = self._sites()
            # Collapsed revetment section: the riprap slumps into the river as rubble and leaves
            # a scar of exposed, wet soil along 35 m of the east bank.
            xe, yc = sites["slump"]
            slump = _disc(x, y, xe, yc, 11.0, 18.0) & ((cls == RIPRAP) | (cls == BANK) | (cls == WATER))
            cls[slump] = RUBBLE
            cls[slump & (x > xe - 2)] = SOIL
            # Deposited sand downstream of a dike.
            xs, ys = sites["deposit"]
            cls[_disc(x, y, xs, ys, 14.0, 10.0) & (cls == WATER)] = SAND
            # Rockfall: blocks on the west bank slope.
            xr, yr = sites["rockfall"]
            blocks = _disc(x, y, xr, yr, 9.0, 7.0) & (self.blocks.rows(r0, r1) > -0.2)
            cls[blocks] = ROCK
            elev[blocks] += 0.8
        return cls, elev.astype(np.float32)


def land_cover(layout: SceneLayout, cell: float, rng: np.random.Generator | None = None,
               epoch: int = 0) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Class raster (uint8), elevation above water (float32, m) and the list of changes of the
    whole reach at once (:class:`LandCover` gives them by row blocks)."""
    cover = LandCover(layout, cell, epoch)
    cls, elev = cover.rows(0, cover.shape[0])
    return cls, elev, cover.changes


class Colouring:
    """RGB uint8 texture of class rasters by row blocks: base colour, per-class texture at
    every scale (the noise of the whole scene, ``shape``, read for each block's rows)."""

    def __init__(self, shape: tuple[int, int], cell: float, rng_seed: int,
                 gain: tuple[float, float, float] = (1, 1, 1), offset: float = 0.0) -> None:
        rng = np.random.default_rng(rng_seed)
        self.fine = FractalNoise(rng, shape, cell, (3.0, 1.0, 0.4, cell))
        self.broad = FractalNoise(rng, shape, cell, (60.0, 20.0, 8.0))
        self.ripple = FractalNoise(rng, shape, cell, (6.0, 2.0))
        self.gain, self.offset = np.asarray(gain, np.float32), offset

    def rows(self, cls: np.ndarray, r0: int) -> np.ndarray:
        """The colours of ``cls``, the class rows r0..r0 + len(cls)."""
        r1 = r0 + cls.shape[0]
        fine, broad, ripple = self.fine.rows(r0, r1), self.broad.rows(r0, r1), self.ripple.rows(r0, r1)
        base = _BASE_RGB[cls]
        amp = _TEXTURE[cls]
        tone = amp * fine + 12.0 * broad
        water = cls == WATER
        tone[water] = 10.0 * broad[water] + 4.0 * ripple[water]
        rgb = base + tone[..., None] * np.array([1.0, 0.95, 0.85], np.float32)
        rgb = rgb * self.gain + self.offset
        return np.clip(rgb, 0, 255).astype(np.uint8)


def colourise(cls: np.ndarray, cell: float, rng_seed: int, gain: tuple[float, float, float] = (1, 1, 1),
              offset: float = 0.0) -> np.ndarray:
    """RGB uint8 texture for a whole class raster at once (:class:`Colouring` by row blocks)."""
    return Colouring(cls.shape, cell, rng_seed, gain, offset).rows(cls, 0)
