"""A lossless Cloud-Optimized GeoTIFF written as its blocks arrive, compressed once: the DOMs,
the co-registered after DOM, and (one band of classes with nodata, no mask, overviews picked by
nearest) the change mask and colour classes.

GDAL's COG driver only copies: a DOM went to a scratch GeoTIFF, and the copy decoded it and
encoded every tile again, on about as much CPU as composing the DOM had taken. Here each 512 px
tile of a DOM is predicted (horizontal differencing) and DEFLATE-compressed once, with ISA-L (``isal``:
271 MB/s against Python's zlib's 57 MB/s and libdeflate's 170 MB/s at level 1 on DOM tiles;
its files 4 % smaller than zlib's, 4.6 % larger than GDAL's libdeflate level 1),
the overviews are averaged from the valid pixels as the blocks arrive (:mod:`.pyramid`), and the
file is laid out at the end exactly as GDAL's COG driver lays it out (:mod:`.layout`), so GDAL
reports ``LAYOUT=COG`` and its validator passes it. :mod:`.sink` takes the blocks: straight into
that layout, or through a scratch GeoTIFF and GDAL's copy for what the direct writer does not
write.
"""

from .pyramid import NodataOverviews, halve_nodata
from .sink import CogSink, DirectCog, TileRows, isal_level, write_cog, writes_direct

__all__ = ["CogSink", "DirectCog", "NodataOverviews", "TileRows", "halve_nodata", "isal_level", "write_cog",
           "writes_direct"]
