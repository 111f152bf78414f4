"""Working projected CRS (UTM of the survey centroid) and meridian convergence, via pyproj."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pyproj import CRS, Proj, Transformer


def utm_epsg(lat: float, lon: float) -> int:
    """EPSG code of the WGS84 UTM zone containing ``(lat, lon)``."""
    zone = int(np.floor((lon + 180.0) / 6.0)) % 60 + 1
    return (32600 if lat >= 0 else 32700) + zone


def cgcs2000_gk3_epsg(lon: float) -> int:
    """EPSG code of the CGCS2000 3-degree Gauss-Krüger zone (central-meridian codes
    EPSG:4534-4554, CM 75 E to 135 E) whose central meridian is nearest to ``lon``."""
    cm = int(round(lon / 3.0)) * 3
    if not 75 <= cm <= 135:
        from ..errors import WaterwayError

        raise WaterwayError(f"longitude {lon:.3f} is outside the CGCS2000 3-degree zones (75-135 E)")
    return GK3_FIRST + (cm - 75) // 3


# The CGCS2000 3-degree Gauss-Krüger zones by central meridian, EPSG:4534 (75 E) to 4554 (135 E).
GK3_FIRST, GK3_LAST = 4534, 4554


def gk3_central_meridian(epsg: int) -> int:
    """Central meridian (degrees east) of a CGCS2000 3-degree Gauss-Krüger zone code."""
    return 75 + 3 * (epsg - GK3_FIRST)


GEOGRAPHIC_OUTPUTS = {4490: "CGCS2000", 4326: "WGS 84"}
# What a run can be written in: None (the survey's UTM zone), CGCS2000 geographic, its GK zones.
OUTPUT_CRS_CHOICES: tuple[int | None, ...] = (None, 4490, *range(GK3_FIRST, GK3_LAST + 1))


def processing_epsg(output_epsg: int, lat: float, lon: float) -> int:
    """The projected CRS (metres) in which a run with a geographic output CRS is computed:
    the CGCS2000 3-degree GK zone for EPSG:4490, the UTM zone for EPSG:4326."""
    if output_epsg == 4490:
        return cgcs2000_gk3_epsg(lon)
    if output_epsg == 4326:
        return utm_epsg(lat, lon)
    raise ValueError(f"EPSG:{output_epsg} is not a supported geographic output CRS")


@dataclass(frozen=True)
class WorkingCRS:
    """A projected CRS in metres with conversions to and from WGS84 geographic coordinates."""

    epsg: int

    @cached_property
    def crs(self) -> CRS:
        return CRS.from_epsg(self.epsg)

    @cached_property
    def _fwd(self) -> Transformer:
        return Transformer.from_crs(4326, self.epsg, always_xy=True)

    @cached_property
    def _inv(self) -> Transformer:
        return Transformer.from_crs(self.epsg, 4326, always_xy=True)

    @cached_property
    def _proj(self) -> Proj:
        return Proj(self.crs)

    @classmethod
    def for_points(cls, lat: np.ndarray, lon: np.ndarray) -> WorkingCRS:
        """The UTM zone of the centroid of the given points."""
        return cls(utm_epsg(float(np.nanmean(lat)), float(np.nanmean(lon))))

    def to_grid(self, lat: np.ndarray | float, lon: np.ndarray | float) -> tuple:
        """WGS84 (lat, lon) in degrees to (easting, northing) in metres."""
        return self._fwd.transform(lon, lat)

    def to_geographic(self, e: np.ndarray | float, n: np.ndarray | float) -> tuple:
        """(easting, northing) to WGS84 (lat, lon) in degrees."""
        lon, lat = self._inv.transform(e, n)
        return lat, lon

    def convergence_deg(self, lat: np.ndarray | float, lon: np.ndarray | float) -> np.ndarray:
        """Meridian convergence in degrees (pyproj sign: true north lies at grid azimuth -gamma)."""
        factors = self._proj.get_factors(lon, lat)
        return np.asarray(factors.meridian_convergence, dtype=float)

    @property
    def easting_first(self) -> bool:
        """Whether the CRS's first axis is easting (GK zones in EPSG order are northing first)."""
        return self.crs.axis_info[0].direction in ("east", "East")
