"""Survey scenes textured with real imagery instead of procedural noise.

The synthetic texture of :mod:`scene` is self-similar noise: every method that matches images
looks good on it. Real ground has repeated roofs, uniform fields and woodland, where whole-frame
matching finds false rotations. Here a scene texture is tiled from real aerial tiles (DSIFN
change-detection pairs, upsampled) and square crops of real drone frames (downsampled), with a
river band of smooth water painted over it, so that the simulator renders real content through
known poses.

Each source is used once per scene where the scene is small enough; a reused source is placed as
far as possible from its other copies (and from sources that show the same ground), because two
copies in overlapping frames would be a repetition no real survey has. All random choices (which
source where, crop, flip, quarter turn) come from the seed alone, so both epochs of a survey share
the layout; the after epoch takes each DSIFN pair's B tile and its label as the change truth.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from .scene import GRASS, SOIL, WATER, SceneLayout, colourise, fractal_noise

RECIPES = ("dsifn", "mini", "mixed")
STATIC_SUFFIX = "-static"     # e.g. "dsifn-static": the after epoch shows the before tiles
DSIFN_FOLDER = "change_pairs_dsifn"
MINI_FOLDER = "dji_mavic_mini_ilkeston"


@dataclass(frozen=True)
class TextureSource:
    """One real image used as texture, with its later image and change label if it has them."""

    before: Path
    after: Path | None = None     # the same ground at a later date (a DSIFN B tile)
    label: Path | None = None     # change truth between before and after (non-zero = changed)
    frame: bool = False           # a large drone frame: several square crops are cut from it
    group: int = 0                # sources of one group may show the same ground


@dataclass
class RealScene:
    """Texture (RGB uint8), class raster (WATER on the river, GRASS on land, SOIL where the
    after epoch changed) and where each patch went (for provenance and tests)."""

    rgb: np.ndarray
    cls: np.ndarray
    changed: np.ndarray
    placements: list[dict] = field(default_factory=list)


def dsifn_sources(folder: str | Path, group0: int = 0) -> list[TextureSource]:
    """The pairs of a DSIFN-style folder (``A/`` before, ``B/`` after, ``label/``), by name."""
    folder = Path(folder)
    out = []
    for k, a in enumerate(sorted((folder / "A").glob("*.png"))):
        b, lab = folder / "B" / a.name, folder / "label" / a.name
        out.append(TextureSource(a, b if b.exists() else None, lab if lab.exists() else None,
                                 group=group0 + k))
    return out


def frame_sources(paths: Sequence[str | Path], group0: int = 0,
                  neighbours: int = 2) -> list[TextureSource]:
    """Drone frames as crop sources; ``neighbours`` consecutive frames share a group because a
    flight's consecutive frames overlap (show the same ground)."""
    return [TextureSource(Path(p), frame=True, group=group0 + k // max(neighbours, 1))
            for k, p in enumerate(sorted(Path(p) for p in paths))]


def recipe_sources(recipe: str, root: str | Path) -> list[TextureSource]:
    """Sources of a named recipe under a real-data root: ``dsifn`` (the DSIFN tiles), ``mini``
    (the Mavic Mini frames), ``mixed`` (both); ``-static`` may be appended (see
    :func:`recipe_is_static`). ``root`` may also be the DSIFN folder or a folder of frames."""
    name = recipe.removesuffix(STATIC_SUFFIX)
    if name not in RECIPES:
        raise ValueError(f"unknown texture recipe {recipe!r} (choose from {', '.join(RECIPES)}, "
                         f"optionally with {STATIC_SUFFIX!r})")
    root = Path(root)
    dsifn = root / DSIFN_FOLDER if (root / DSIFN_FOLDER).is_dir() else root
    mini = root / MINI_FOLDER if (root / MINI_FOLDER).is_dir() else root
    out: list[TextureSource] = []
    if name in ("dsifn", "mixed"):
        out += dsifn_sources(dsifn)
    if name in ("mini", "mixed"):
        frames = [p for p in mini.iterdir() if p.suffix.lower() in (".jpg", ".jpeg")]
        out += frame_sources(frames, group0=len(out))
    if not out:
        raise ValueError(f"no texture images for recipe {recipe!r} under {root}")
    return out


def recipe_is_static(recipe: str) -> bool:
    """Whether the after epoch shows the before images (same texture, no real change)."""
    return recipe.endswith(STATIC_SUFFIX)


def _read_rgb(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"cannot decode texture image {path}")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _patches(sources: Sequence[TextureSource], rng: np.random.Generator,
             crop_px: int) -> list[tuple[TextureSource, tuple[int, int, int]]]:
    """(source, (x, y, side)) square crops: a tile's central square, or crops side by side
    along a frame."""
    out = []
    for src in sources:
        with Image.open(src.before) as im:
            w, h = im.size
        if not src.frame:
            side = min(w, h)
            out.append((src, ((w - side) // 2, (h - side) // 2, side)))
            continue
        side = min(crop_px, h, w)
        n = max(w // side, 1)
        seg = w / n
        for i in range(n):
            x = int(i * seg + rng.integers(0, max(int(seg) - side, 0) + 1))
            y = int(rng.integers(0, h - side + 1))
            out.append((src, (min(x, w - side), y, side)))
    return out


def _assign(slots: list[tuple[int, int]], patches: list, rng: np.random.Generator) -> list[int]:
    """Patch index per slot: least-used first, then farthest from slots of the same group."""
    uses = np.zeros(len(patches), int)
    placed: dict[int, list[tuple[int, int]]] = {}
    out = []
    for r, c in slots:
        cand = np.flatnonzero(uses == uses.min())
        dist = []
        for k in cand:
            others = placed.get(patches[k][0].group, [])
            dist.append(min((np.hypot(r - a, c - b) for a, b in others), default=np.inf))
        dist = np.array(dist)
        best = cand[dist >= dist.max() - 1e-9]
        k = int(rng.choice(best))
        uses[k] += 1
        placed.setdefault(patches[k][0].group, []).append((r, c))
        out.append(k)
    return out


def _ramp(n: int, f: int) -> np.ndarray:
    i = np.arange(n, dtype=np.float32) + 0.5
    return np.minimum(1.0, np.minimum(i, n - i) / max(f, 1)).astype(np.float32)


def river_alpha(layout: SceneLayout, shape: tuple[int, int], cell: float,
                shore_m: float = 1.5) -> np.ndarray:
    """Water fraction per cell of the river band of ``layout`` (the shoreline of
    :func:`scene.land_cover`: same centreline, width and wobble), soft over ``shore_m``."""
    h, w = shape
    y = (h - 0.5 - np.arange(h, dtype=np.float32))[:, None] * cell
    x = (np.arange(w, dtype=np.float32) + 0.5)[None, :] * cell
    wobble = fractal_noise(np.random.default_rng(layout.seed + 11), (h, w), cell, (60, 20, 6)) * 3.0
    half = layout.river_width / 2 + 8 * np.sin(2 * np.pi * y / 410.0)
    dist = np.abs(x - layout.centreline(y)) - half + wobble
    return np.clip(0.5 - dist / shore_m, 0.0, 1.0).astype(np.float32)


def water_texture(shape: tuple[int, int], cell: float, seed: int,
                  gain: tuple[float, float, float] = (1.0, 1.0, 1.0), offset: float = 0.0,
                  coarse: int = 4) -> np.ndarray:
    """Smooth, low-texture water (scene.py's WATER colour and ripples), float32 RGB. Its finest
    feature is 2 m, so it is made ``coarse`` times coarser and upsampled: the same look at a
    sixteenth of the cost."""
    h, w = shape
    small = (int(np.ceil(h / coarse)) + 1, int(np.ceil(w / coarse)) + 1)
    rgb = colourise(np.full(small, WATER, np.uint8), cell * coarse, seed, gain, offset)
    up = cv2.resize(rgb.astype(np.float32), (small[1] * coarse, small[0] * coarse),
                    interpolation=cv2.INTER_LINEAR)
    return up[:h, :w]


def build_real_scene(sources: Sequence[TextureSource], shape: tuple[int, int], cell: float,
                     seed: int, epoch: int = 0, layout: SceneLayout | None = None,
                     patch_cells: int = 640, crop_px: int = 1500, feather_m: float = 4.0,
                     gain: tuple[float, float, float] = (1.0, 1.0, 1.0), offset: float = 0.0,
                     use_after: bool = True) -> RealScene:
    """A ``shape`` (rows, cols) scene of ``cell``-metre cells tiled with real image patches.

    Each patch is ``patch_cells`` square (a 256-px DSIFN tile is upsampled 2.5x, INTER_CUBIC, so a
    tile pixel spans about 1.75 frame pixels at the simulator's cell of 0.7 GSD; a ``crop_px``
    crop of a drone frame is downsampled), randomly flipped and quarter-turned, feathered into its
    neighbours over ``feather_m``. ``layout`` paints its river as smooth water. In epoch 1 with
    ``use_after``, sources with an after image show it and their label marks ``changed``; other
    sources take ``gain``/``offset`` (the simulator's radiometric change between epochs).
    """
    if not sources:
        raise ValueError("no texture source")
    h, w = shape
    t = int(patch_cells)
    f = max(int(round(feather_m / cell)), 4)
    pitch = t - f
    rows, cols = int(np.ceil((h - f) / pitch)), int(np.ceil((w - f) / pitch))
    r_start = (h - (rows * pitch + f)) // 2
    c_start = (w - (cols * pitch + f)) // 2
    alpha = river_alpha(layout, shape, cell) if layout is not None else np.zeros(shape, np.float32)
    rng = np.random.default_rng(seed)
    patches = _patches(sources, rng, crop_px)
    slots = []
    for r in range(rows):
        for c in range(cols):
            r0, c0 = r_start + r * pitch, c_start + c * pitch
            win = alpha[max(r0, 0):max(r0 + t, 0), max(c0, 0):max(c0 + t, 0)]
            if win.size and win.min() < 1.0:
                slots.append((r0, c0))
    centre = np.array([h / 2 - t / 2, w / 2 - t / 2])
    order = sorted(range(len(slots)), key=lambda i: (np.hypot(*(np.array(slots[i]) - centre)), i))
    slots = [slots[i] for i in order]
    choice = _assign([(r0 / pitch, c0 / pitch) for r0, c0 in slots], patches, rng)
    turns = rng.integers(0, 4, len(slots))
    flips = rng.integers(0, 2, len(slots)).astype(bool)
    num = np.zeros((h, w, 3), np.float32)
    den = np.zeros((h, w), np.float32)
    lab = np.zeros((h, w), np.float32)
    weight = np.outer(_ramp(t, f), _ramp(t, f))
    cache: dict[Path, np.ndarray] = {}
    placements = []
    for (r0, c0), k, turn, flip in zip(slots, choice, turns, flips):
        src, (x, y, side) = patches[k]
        after = epoch == 1 and use_after and src.after is not None
        path = src.after if after else src.before
        if path not in cache:
            cache[path] = _read_rgb(path)
        img = cache[path]
        crop = img[y:y + side, x:x + side]
        interp = cv2.INTER_CUBIC if t > min(crop.shape[:2]) else cv2.INTER_AREA
        patch = cv2.resize(crop, (t, t), interpolation=interp).astype(np.float32)
        if not after:
            patch = patch * np.asarray(gain, np.float32) + offset
        label = np.zeros((t, t), np.float32)
        if after and src.label is not None:
            raw = cv2.imread(str(src.label), cv2.IMREAD_GRAYSCALE)
            label = cv2.resize(raw[y:y + side, x:x + side], (t, t), interpolation=cv2.INTER_NEAREST)
            label = (label > 0).astype(np.float32)
        patch, label = np.rot90(patch, turn), np.rot90(label, turn)
        if flip:
            patch, label = patch[:, ::-1], label[:, ::-1]
        rs, cs = slice(max(r0, 0), min(r0 + t, h)), slice(max(c0, 0), min(c0 + t, w))
        ps, qs = slice(rs.start - r0, rs.stop - r0), slice(cs.start - c0, cs.stop - c0)
        wgt = weight[ps, qs]
        num[rs, cs] += np.clip(patch[ps, qs], 0, 255) * wgt[..., None]
        den[rs, cs] += wgt
        lab[rs, cs] += label[ps, qs] * wgt
        placements.append({"row": int(r0), "col": int(c0), "size": t, "source": str(path),
                           "crop": (int(x), int(y), int(side)), "turn": int(turn), "flip": bool(flip)})
    land = num / np.maximum(den, 1e-6)[..., None]
    changed = lab / np.maximum(den, 1e-6) > 0.5
    cls = np.full(shape, GRASS, np.uint8)
    if layout is not None and alpha.max() > 0:
        water = water_texture(shape, cell, seed + 100, gain, offset)
        land = land * (1 - alpha[..., None]) + water * alpha[..., None]
        cls[alpha > 0.5] = WATER
    changed &= cls != WATER
    if epoch == 1:
        cls[changed] = SOIL
    rgb = np.clip(np.rint(land), 0, 255).astype(np.uint8)
    return RealScene(rgb, cls, changed, placements)


def real_scene(recipe: str, root: str | Path | None, shape: tuple[int, int], cell: float, seed: int,
               epoch: int = 0, layout: SceneLayout | None = None,
               gain: tuple[float, float, float] = (1.0, 1.0, 1.0), offset: float = 0.0) -> RealScene:
    """The scene of a named recipe (:func:`recipe_sources`) for the simulator."""
    if root is None:
        raise ValueError(f"texture recipe {recipe!r} needs the folder of its images (texture_dir)")
    return build_real_scene(recipe_sources(recipe, root), shape, cell, seed, epoch, layout,
                            gain=gain, offset=offset, use_after=not recipe_is_static(recipe))
