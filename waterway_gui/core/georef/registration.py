"""Block-wise phase correlation between two co-gridded rasters (used for DOM accuracy against
truth and for co-registering two epochs)."""

from __future__ import annotations

import cv2
import numpy as np


def block_shifts(ref: np.ndarray, mov: np.ndarray, valid: np.ndarray, block: int = 128,
                 min_valid: float = 0.95, min_response: float = 0.1,
                 min_texture: float = 2.0, sigma: float = 1.0) -> np.ndarray:
    """Shifts (dx, dy) in pixels of ``mov`` relative to ``ref`` per textured block.

    Returns rows ``(x_centre, y_centre, dx, dy, response)``; a positive dx means the content of
    ``mov`` lies to the right of the same content in ``ref``.
    """
    win = cv2.createHanningWindow((block, block), cv2.CV_64F)
    if sigma > 0:
        # Suppress frequencies near Nyquist, where resampling aliases bias the sub-pixel peak.
        ref = cv2.GaussianBlur(ref.astype(np.float32), (0, 0), sigma)
        mov = cv2.GaussianBlur(mov.astype(np.float32), (0, 0), sigma)
    rows = []
    h, w = ref.shape
    for y in range(0, h - block + 1, block):
        for x in range(0, w - block + 1, block):
            if valid[y:y + block, x:x + block].mean() < min_valid:
                continue
            a = ref[y:y + block, x:x + block].astype(np.float64)
            b = mov[y:y + block, x:x + block].astype(np.float64)
            if a.std() < min_texture or b.std() < min_texture:
                continue
            (dx, dy), resp = cv2.phaseCorrelate(a - a.mean(), b - b.mean(), win)
            if resp >= min_response:
                rows.append((x + block / 2, y + block / 2, dx, dy, resp))
    return np.array(rows).reshape(-1, 5)
