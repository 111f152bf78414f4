"""Direct georeferencing: tie points, the ground (plane or DEM), seams, block phase correlation, the check figure."""
