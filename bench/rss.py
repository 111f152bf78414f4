"""Peak resident memory of this process and all its descendants (worker processes, GDAL
children), sampled from Linux /proc every 50 ms by a thread."""

from __future__ import annotations

import os
import threading
from pathlib import Path


def _rss_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def _children() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d.name))
    return kids


def tree_rss_mb(root: int | None = None) -> float:
    """RSS of ``root`` (default: this process) and its descendants, MB."""
    root = root or os.getpid()
    kids = _children()
    total, todo = 0, [root]
    while todo:
        pid = todo.pop()
        total += _rss_kb(pid)
        todo += kids.get(pid, [])
    return total / 1024.0


class PeakRss:
    """``with PeakRss() as p: ...`` then ``p.mb`` (peak of the tree) and ``p.base_mb`` (before)."""

    def __init__(self, interval_s: float = 0.05) -> None:
        self.interval = interval_s
        self.mb = 0.0
        self.base_mb = 0.0
        self._stop = threading.Event()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.mb = max(self.mb, tree_rss_mb())
            self._stop.wait(self.interval)

    def __enter__(self) -> PeakRss:
        self.base_mb = tree_rss_mb()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.mb = max(self.mb, tree_rss_mb())
