"""What a pass over a survey's frames holds, bounded whatever the number of frames: frame
features kept on disk between passes (:class:`FeatureStore`) and the pairs matched in an order
that needs few frames at once (:func:`pair_order`).

A frame's SIFT features at the tie pass's options are about 2-3 MB (6000 descriptors of 128
float32); an epoch kept every frame's in memory for the check's fresh pass, and the robust
stage every frame's at its own options: 76 MB for 35 frames of 20 MP, 0.9 GB for 300. The store
writes each frame's keypoints and descriptors to a file in a temporary folder (the run folder
where there is one: a laptop's ``/tmp`` is often memory) and keeps the few most recently used
in memory. SIFT's descriptors are whole numbers from 0 to 255 held as float32: they are stored
as bytes (a quarter of the size) and read back as the same float32 values, so what a pass reads
is bit for bit what was detected (a frame whose descriptors are not whole bytes is stored as
float32).
"""

from __future__ import annotations

import shutil
import tempfile
import threading
import weakref
from collections import OrderedDict
from collections.abc import Hashable, Iterator, MutableMapping
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix, diags
from scipy.sparse.csgraph import reverse_cuthill_mckee
from scipy.sparse.linalg import ArpackError, eigsh

from .matching import FrameFeatures

MEMORY_ITEMS = 8   # frames' features kept in memory: a pair's two frames, twice over, and their neighbours


class FeatureStore(MutableMapping):
    """``store[key] = features``, ``store[key]``: :class:`FrameFeatures` by any hashable key, on
    disk in a temporary folder under ``folder`` (the system's temporary folder by default), the
    ``memory_items`` most recently used also in memory. Thread-safe. The folder is removed by
    :meth:`close` (or on leaving a ``with`` block, or when the store is collected)."""

    def __init__(self, folder: str | Path | None = None, memory_items: int = MEMORY_ITEMS) -> None:
        self._dir = Path(tempfile.mkdtemp(prefix=".features-", dir=folder))
        self._files: dict[Hashable, Path] = {}
        self._memory: OrderedDict[Hashable, FrameFeatures] = OrderedDict()
        self._items = max(int(memory_items), 0)
        self._written = 0
        self._lock = threading.Lock()
        self._closed = weakref.finalize(self, shutil.rmtree, self._dir, True)

    @property
    def folder(self) -> Path:
        """Where the features are kept."""
        return self._dir

    def __setitem__(self, key: Hashable, features: FrameFeatures) -> None:
        desc = features.desc
        small = desc.astype(np.uint8) if desc.dtype == np.float32 else None
        if small is None or not np.array_equal(small, desc):
            small = desc                      # not whole bytes: kept as it is
        with self._lock:
            self._written += 1
            path = self._dir / f"{self._written}.npz"
        with open(path, "wb") as fh:
            np.savez(fh, uv=features.uv, desc=small, float32=np.array(desc.dtype == np.float32))
        with self._lock:
            old = self._files.get(key)
            self._files[key] = path
            self._remember(key, features)
        if old is not None:
            old.unlink(missing_ok=True)

    def __getitem__(self, key: Hashable) -> FrameFeatures:
        with self._lock:
            if key in self._memory:
                self._memory.move_to_end(key)
                return self._memory[key]
            path = self._files[key]
        with np.load(path, allow_pickle=False) as z:
            desc = z["desc"]
            if bool(z["float32"]) and desc.dtype != np.float32:
                desc = desc.astype(np.float32)
            features = FrameFeatures(z["uv"], desc)
        with self._lock:
            self._remember(key, features)
        return features

    def _remember(self, key: Hashable, features: FrameFeatures) -> None:
        if not self._items:
            return
        self._memory[key] = features
        self._memory.move_to_end(key)
        while len(self._memory) > self._items:
            self._memory.popitem(last=False)

    def __delitem__(self, key: Hashable) -> None:
        with self._lock:
            self._memory.pop(key, None)
            path = self._files.pop(key)
        path.unlink(missing_ok=True)

    def __contains__(self, key: object) -> bool:
        return key in self._files

    def __iter__(self) -> Iterator[Hashable]:
        return iter(list(self._files))

    def __len__(self) -> int:
        return len(self._files)

    def close(self) -> None:
        """Remove the store's folder (its features are gone)."""
        with self._lock:
            self._files.clear()
            self._memory.clear()
        self._closed()

    def __enter__(self) -> FeatureStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


SPECTRAL_MAX_FRAMES = 50_000   # the spectral numbering's sparse eigenproblem


def pair_order(pairs: list[tuple], n_frames: int) -> list[int]:
    """An order of ``pairs`` (indexes into it; each pair's first two items are its frames) in
    which each frame is needed over a short stretch: the pairs sorted by their later frame in a
    numbering of the frames, the numbering that needs the fewest frames at once of three (as
    flown, which holds a strip and a bit; along the pairs' graph's Fiedler vector, which sweeps
    across the strips of a long survey; reverse Cuthill-McKee). A frame is needed from its own
    turn to its last neighbour's, so a pass holds about as many frames as the narrower side of
    the survey has, whatever its length (10 strips of 30 frames: 13 at once, 32 as flown)."""
    if not pairs:
        return []
    i = np.array([p[0] for p in pairs])
    j = np.array([p[1] for p in pairs])
    best: tuple[int, list[int]] | None = None
    for rank in _numberings(i, j, n_frames):
        ri, rj = rank[i], rank[j]
        order = np.lexsort((np.minimum(ri, rj), np.maximum(ri, rj)))
        held = most_held(i[order], j[order], n_frames)
        if best is None or held < best[0]:
            best = (held, [int(m) for m in order])
    return best[1]


def _numberings(i: np.ndarray, j: np.ndarray, n: int) -> list[np.ndarray]:
    """Candidate numberings of the frames (rank of each frame) for :func:`pair_order`."""
    out = [np.arange(n)]
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    graph = graph + graph.T
    out.append(_rank(reverse_cuthill_mckee(graph, symmetric_mode=True)))
    if 2 < n <= SPECTRAL_MAX_FRAMES:
        graph.data[:] = 1.0
        lap = diags(np.asarray(graph.sum(axis=1)).ravel()) - graph
        try:
            # The two smallest eigenpairs by shift-invert just below zero (a sparse factorisation).
            vals, vecs = eigsh(lap.tocsc(), k=2, sigma=-1e-3, which="LM",
                               v0=np.random.default_rng(0).random(n))
            fiedler = vecs[:, int(np.argsort(vals)[1])]
            out.append(_rank(np.argsort(fiedler, kind="stable")))
        except (ArpackError, RuntimeError, ValueError):
            pass                     # the other numberings remain
    return out


def _rank(order: np.ndarray) -> np.ndarray:
    rank = np.empty(len(order), int)
    rank[order] = np.arange(len(order))
    return rank


def most_held(i: np.ndarray, j: np.ndarray, n_frames: int) -> int:
    """The most frames needed at once when the pairs ``(i[m], j[m])`` are taken in turn: a
    frame from its first pair to its last."""
    steps = np.arange(len(i))
    first = np.full(n_frames, len(i))
    last = np.full(n_frames, -1)
    for side in (i, j):
        np.minimum.at(first, side, steps)
        np.maximum.at(last, side, steps)
    used = last >= 0
    change = np.zeros(len(i) + 1, int)
    np.add.at(change, first[used], 1)
    np.add.at(change, last[used] + 1, -1)
    return int(np.cumsum(change).max())
