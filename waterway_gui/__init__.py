"""Waterway Inspector: UAV waterway inspection with EKF POS refinement and change detection."""

__version__ = "0.1.0"
