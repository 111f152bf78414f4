"""Peak resident memory of this process and all its descendants (worker processes, GDAL
children), sampled from Linux /proc by a thread: the core's own meter
(:mod:`waterway_gui.core.memory`), with the names the benches use."""

from __future__ import annotations

from waterway_gui.core.memory import PeakSampler, tree_cpu_s, tree_rss_mb

__all__ = ["PeakRss", "PeakSampler", "tree_cpu_s", "tree_rss_mb"]


class PeakRss(PeakSampler):
    """``with PeakRss() as p: ...`` then ``p.mb`` (peak of the tree) and ``p.base_mb`` (before).
    Every 0.25 s: a sample reads every /proc/PID/stat, 4.2 ms with 77 processes in a slow hour,
    which at 50 ms took 8 % of a core from the step it measured."""

    def __init__(self, interval_s: float = 0.25) -> None:
        super().__init__(tree_rss_mb, interval_s)

    @property
    def mb(self) -> float:
        return self.peak

    @property
    def base_mb(self) -> float:
        return self.base
