"""Parameters and results of the detect step."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

# IR-MAD's D is stored as 10·sqrt(Z), tenths of a standard deviation, on the paper's 0-255 scale of D.
IRMAD_SCALE = 10.0


@dataclass
class ChangeOptions:
    """Parameters of the detect step."""

    method: str = "difference"          # methods.METHODS: the paper's "difference" or "irmad"
    threshold: float | str = "auto"     # a value of D, "auto" (the method's own) or thresholds.THRESHOLDS
    k_sigma: float = 2.5
    probability: float = 0.999          # IR-MAD: change probability of the chi-square threshold
    hysteresis: float = 0.6             # regions grow down to this fraction of the threshold (1 = off)
    weights: tuple[float, ...] = (1.0, 1.0, 1.0)
    min_area_m2: float = 4.0
    morph_radius_px: int = 4            # opening: specks thinner than 2 r + 1 px are not changes
    close_radius_px: int = 8            # closing: gaps up to 2 r px inside one change are bridged
    merge_m: float = 0.5                # fragments of one change closer than this are one region
    normalize: bool = True              # difference method: per-band gain/offset from invariant pixels
    coregister: bool = True
    local_coregister: bool = True       # also remove local (non-affine) misregistration
    field_block: int = 128              # px, block of the local shift field
    aoi: str | None = None              # GeoJSON polygon(s) to keep
    water_mask: str | None = None       # GeoJSON polygon(s) or raster (nonzero = water) to drop
    auto_water: bool = True             # also drop areas that are smooth water in both epochs
    water_texture: float = 4.0          # local grey std (DN) below which a pixel looks like water
    water_min_area_m2: float = 400.0
    ignore_shadows: bool = False        # drop differences of brightness only where one epoch is dark
    ignore_vegetation: bool = False     # drop pixels that are vegetation in both epochs
    smooth_sigma_px: float = 1.0        # low-pass both epochs before differencing (0 = plain)
    edge_px: int = 4                    # ignore this many px along the edge of the common coverage
    classes: int = 5


def significance_of(area_m2: float, mean_d: float, threshold: float) -> float:
    """Area x mean D / threshold: what orders region lists (a large, strong change first); a
    region without a finite mean D counts by its area alone times zero."""
    mean_d = mean_d if np.isfinite(mean_d) else 0.0
    return float(area_m2 * mean_d / max(threshold, 1e-6))


@dataclass
class Region:
    """One changed area; ``significance`` = area × mean D / threshold orders the list."""

    id: int
    area_m2: float
    perimeter_m: float
    centroid_e: float
    centroid_n: float
    lat: float
    lon: float
    mean_d: float
    max_d: float
    bbox: tuple[float, float, float, float]
    geometry: dict = field(repr=False, default_factory=dict)
    significance: float = 0.0


@dataclass
class ChangeResult:
    """Figures of a detect run."""

    threshold: float
    threshold_method: str
    class_bounds: list[float]
    coreg_shift_px: tuple[float, float]
    coreg_residual_px: float | None
    gains: list[list[float]]
    changed_area_m2: float
    common_area_m2: float
    regions: list[Region]
    method: str = "difference"
    grow_threshold: float | None = None
    irmad: dict | None = None
    unit: str = "DN"
    index: dict | None = None           # the threshold index built: floor, pixels, pieces, build time (s)

    def summary(self) -> dict:
        d = asdict(self)
        d["regions"] = len(self.regions)
        return d
