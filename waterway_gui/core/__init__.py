"""Processing core of Waterway Inspector. Pure Python/NumPy/OpenCV; never imports Qt."""
