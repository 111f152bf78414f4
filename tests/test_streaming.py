"""What a pass over a survey's frames holds does not grow with the number of frames (issue 38):
frame features kept on disk and read back bit for bit, the pairs matched in an order that needs
few frames at once, and a frame let go by the loader once its last pair is matched, the ties
unchanged."""

from __future__ import annotations

import threading

import cv2
import numpy as np
import pytest

from waterway_gui.core.georef import blocks, matching
from waterway_gui.core.georef.blocks import ImageLoader, make_ground
from waterway_gui.core.georef.matching import FrameFeatures, MatchOptions, detect_features
from waterway_gui.core.georef.streaming import FeatureStore, most_held, pair_order
from waterway_gui.core.survey.reader import read_survey


def _texture(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.integers(0, 255, (600, 800), dtype=np.uint8), (0, 0), 2.0)


def test_stored_features_read_back_bit_for_bit_from_disk(tmp_path):
    real = detect_features(_texture(), MatchOptions(max_dim=800, n_features=2000))
    assert len(real.uv) > 500 and real.desc.dtype == np.float32
    odd = FrameFeatures(np.random.default_rng(1).normal(size=(40, 2)),
                        np.random.default_rng(2).random((40, 128)).astype(np.float32))  # not whole bytes
    with FeatureStore(tmp_path, memory_items=0) as store:     # nothing in memory: every read from disk
        store[(0, 800, 2000)] = real
        store[7] = odd
        store[8] = FrameFeatures(np.zeros((0, 2)), np.zeros((0, 128), np.float32))
        folder = store.folder
        assert folder.parent == tmp_path and len(list(folder.iterdir())) == 3
        for key, want in (((0, 800, 2000), real), (7, odd)):
            got = store[key]
            assert got.desc.dtype == want.desc.dtype and got.uv.dtype == want.uv.dtype
            assert np.array_equal(got.desc, want.desc) and np.array_equal(got.uv, want.uv)
        assert store[8].desc.shape == (0, 128)
        assert (0, 800, 2000) in store and 9 not in store and len(store) == 3
        # Whole-byte descriptors take a quarter of their float32 size on disk.
        assert min(p.stat().st_size for p in folder.iterdir() if p.stat().st_size > 10_000) < 0.4 * real.desc.nbytes
    assert not folder.exists()


def test_the_store_keeps_only_a_few_frames_in_memory_and_is_safe_between_threads(tmp_path):
    f = detect_features(_texture(), MatchOptions(max_dim=800, n_features=500))
    with FeatureStore(tmp_path, memory_items=3) as store:
        for k in range(20):
            store[k] = f
        assert len(store._memory) == 3
        seen = []

        def read(k: int) -> None:
            seen.append(np.array_equal(store[k].desc, f.desc))

        threads = [threading.Thread(target=read, args=(k,)) for k in range(20)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert all(seen) and len(seen) == 20 and len(store._memory) == 3


def _grid_pairs(strips: int, per_strip: int) -> list[tuple[int, int]]:
    """Forward and side pairs of a serpentine flight (frames numbered as flown)."""
    at = {}
    for s in range(strips):
        for p in range(per_strip):
            at[(s, p if s % 2 == 0 else per_strip - 1 - p)] = s * per_strip + p
    pairs = set()
    for (s, c), k in at.items():
        for ds, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
            if (s + ds, c + dc) in at:
                pairs.add(tuple(sorted((k, at[(s + ds, c + dc)]))))
    return sorted(pairs)


def _most_held(pairs: list[tuple[int, int]], order: list[int]) -> int:
    """The most frames needed at once: a frame from its first pair in ``order`` to its last
    (counted here step by step, not with the core's helper)."""
    first, last = {}, {}
    for n, m in enumerate(order):
        for k in pairs[m]:
            first.setdefault(k, n)
            last[k] = n
    return max(sum(first[k] <= n <= last[k] for k in first) for n in range(len(order)))


@pytest.mark.parametrize("strips", [2, 5, 10])
def test_the_pair_order_holds_as_many_frames_whatever_the_length_of_the_strips(strips):
    held = []
    for per_strip in (7, 30, 60):
        pairs = _grid_pairs(strips, per_strip)
        order = pair_order(pairs, strips * per_strip)
        assert sorted(order) == list(range(len(pairs)))
        held.append(_most_held(pairs, order))
        assert held[-1] == most_held(*np.array([pairs[m] for m in order]).T, strips * per_strip)
        # In the pairs' own order (by first frame) a frame waits for the next strip's pass.
        assert _most_held(pairs, list(range(len(pairs)))) >= per_strip
    # Measured: 4, 8 and 9-13 frames for 2, 5 and 10 strips, against 9, 32, 62 as flown.
    assert max(held[1:]) == min(held[1:]) <= 2 * min(strips, 7) + 2, held
    assert held[0] <= held[1]


@pytest.fixture(scope="module")
def survey(sim_small):
    s = read_survey(sim_small / "before")
    return s, make_ground(s)


def test_ties_are_those_of_a_pass_holding_every_frame_and_frames_are_let_go(survey, tmp_path, monkeypatch):
    s, g = survey
    poses = s.poses()
    kept = {}
    want = blocks.survey_ties(s, poses, g, features=kept)        # every frame's features in a dict
    assert len(kept) == len(s.exposures)
    largest, released = [0], []
    real_call, real_release = ImageLoader.__call__, ImageLoader.release

    def call(self, k):
        img = real_call(self, k)
        largest[0] = max(largest[0], len(self._cache))
        return img

    def release(self, k):
        released.append(k)
        real_release(self, k)

    monkeypatch.setattr(ImageLoader, "__call__", call)
    monkeypatch.setattr(ImageLoader, "release", release)
    store = FeatureStore(tmp_path, memory_items=2)
    got = blocks.survey_ties(s, poses, g, features=store)
    assert [(t.i, t.j, t.kind, t.candidates) for t in got] == [(t.i, t.j, t.kind, t.candidates) for t in want]
    for a, b in zip(got, want):
        assert np.array_equal(a.uv_i, b.uv_i) and np.array_equal(a.uv_j, b.uv_j)
    assert sorted(released) == sorted({k for t in got for k in (t.i, t.j)})
    pairs = [(t.i, t.j) for t in got]
    order = pair_order(pairs, len(s.exposures))
    # No more frames held than the order needs at once, and the two threads' frames in flight.
    assert largest[0] <= most_held(*np.array([pairs[m] for m in order]).T, len(s.exposures)) + 2
    assert largest[0] < len(s.exposures) - 2, largest
    # The check's pass reads the same features back from the store: no SIFT.
    calls = []
    monkeypatch.setattr(matching, "detect_features", lambda *a, **k: calls.append(1))
    again = blocks.survey_ties(s, poses, g, features=store)
    assert calls == [] and all(np.array_equal(a.uv_j, b.uv_j) for a, b in zip(again, want))
    store.close()


def test_what_a_killed_refine_leaves_in_the_run_folder_the_next_command_removes(tmp_path):
    from waterway_gui.core.runfolder import STAGING_PREFIX, RunFolder

    work = tmp_path / f"{STAGING_PREFIX}refine.abc123"
    work.mkdir()
    store = FeatureStore(work)
    store[0] = FrameFeatures(np.zeros((1, 2)), np.zeros((1, 128), np.float32))
    store._closed.detach()                  # killed: nothing removed the folder
    (tmp_path / "before_ties.npz").write_bytes(b"kept")
    RunFolder(tmp_path).clean_stale()
    assert not work.exists() and (tmp_path / "before_ties.npz").exists()
