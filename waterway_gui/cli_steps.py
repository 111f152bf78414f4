"""Sub-commands of ``waterway-inspect`` for the processing steps (ortho, seams, refine, detect, run)."""

from __future__ import annotations

import argparse


def add_step_parsers(sub: argparse._SubParsersAction) -> None:
    """Register the processing-step sub-commands."""
    return None
