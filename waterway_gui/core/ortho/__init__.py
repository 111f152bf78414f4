"""Step 2 of the paper: orthorectification and DOM mosaics (tiled GeoTIFF, overviews, COG)."""
