"""The threshold index's canvas: every piece of F and D laid out once in one image, so that a
threshold labels all the pieces in one pass (:mod:`.levels`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import regions as rg


@dataclass
class Canvas:
    """Every piece laid out once in one image (shelves of pieces, a gap of -inf between them, so
    that no two pieces touch): a threshold labels all of them in one pass. ``origin``: each
    piece's row and column in it; the pixels of the pieces' first and last rows on a row
    block's border, by block, as (canvas index, raster column) for the join across borders."""

    f: np.ndarray
    d: np.ndarray
    bins: np.ndarray            # D's histogram bin of every pixel (int16)
    origin: np.ndarray          # (m, 2)
    shelves: np.ndarray         # first canvas row of every shelf
    keys: np.ndarray            # sorted shelf * width + column of the pieces, and the piece of each
    key_piece: np.ndarray
    tops: dict[int, tuple[np.ndarray, np.ndarray]]
    bottoms: dict[int, tuple[np.ndarray, np.ndarray]]

    def piece_of(self, top: np.ndarray, left: np.ndarray) -> np.ndarray:
        """The piece holding each canvas position (a label's box corner)."""
        shelf = np.searchsorted(self.shelves, top, side="right") - 1
        at = np.searchsorted(self.keys, shelf * self.f.shape[1] + left, side="right") - 1
        return self.key_piece[at]


CANVAS_W = 2048
GAP = np.float32(-np.inf)


def layout(pieces: np.ndarray, blocks: np.ndarray, f: np.ndarray, d: np.ndarray) -> Canvas:
    """The pieces in shelves of one image, tallest first (see :class:`Canvas`)."""
    hw = pieces[:, 3:5]
    width = max(CANVAS_W, int(hw[:, 1].max()) + 1) if len(pieces) else CANVAS_W
    origin = np.zeros((len(pieces), 2), np.int64)
    shelves, y, x, shelf_h = [0], 0, 0, 0
    for p in np.lexsort((-hw[:, 1], -hw[:, 0])):
        h, w = (int(v) for v in hw[p])
        if x + w > width:
            y, x, shelf_h = y + shelf_h + 1, 0, 0
            shelves.append(y)
        origin[p] = (y, x)
        x, shelf_h = x + w + 1, max(shelf_h, h)
    height = max(y + shelf_h, 1)
    cf = np.full((height, width), GAP, np.float32)
    cd = np.zeros((height, width), np.float32)
    tops: dict[int, list] = {}
    bottoms: dict[int, list] = {}
    for (y0, x0), (b, r, c, h, w, off) in zip(origin, pieces):
        cf[y0:y0 + h, x0:x0 + w] = f[off:off + h * w].reshape(h, w)
        cd[y0:y0 + h, x0:x0 + w] = d[off:off + h * w].reshape(h, w)
        r0, r1 = blocks[b]
        for row, at, side in ((0, r == r0, tops), (h - 1, r + h == r1, bottoms)):
            if at:
                inside = np.flatnonzero(cf[y0 + row, x0:x0 + w] > -1)
                side.setdefault(int(b), []).append(((y0 + row) * width + x0 + inside, c + inside))
    shelf_of = np.searchsorted(np.array(shelves), origin[:, 0], side="right") - 1
    key = shelf_of * width + origin[:, 1]
    order = np.argsort(key, kind="stable")

    def joined(side: dict[int, list]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        return {b: (np.concatenate([i for i, _ in v]), np.concatenate([c for _, c in v])) for b, v in side.items()}

    return Canvas(cf, cd, rg.bin_of(cd).astype(np.int16), origin, np.array(shelves, np.int64), key[order],
                   order, joined(tops), joined(bottoms))
