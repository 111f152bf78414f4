"""Parameters and results of the detect step."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..settings import check_choices, choice, is_finite, require

# IR-MAD's D is stored as 10·sqrt(Z), tenths of a standard deviation, on the paper's 0-255 scale of D.
IRMAD_SCALE = 10.0


@dataclass
class ChangeOptions:
    """Parameters of the detect step."""

    # methods.METHODS: the paper's "difference" or "irmad"
    method: str = choice("difference", ("difference", "irmad"), "change detection method")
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

    def __post_init__(self) -> None:
        from .thresholds import ALIASES, THRESHOLDS

        check_choices(self)
        names = ("auto", *THRESHOLDS, *ALIASES)
        t = self.threshold
        require(t.lower() in names if isinstance(t, str) else is_finite(t) and t >= 0, "threshold",
                f"a value of D >= 0 or one of {', '.join(names)}", t)
        require(0.5 < self.probability < 1, "probability", "strictly between 0.5 and 1", self.probability)
        require(0 < self.hysteresis <= 1, "hysteresis", "a fraction in (0, 1]", self.hysteresis)
        require(len(self.weights) > 0 and all(is_finite(w) and w >= 0 for w in self.weights)
                and any(w > 0 for w in self.weights), "weights", "band weights >= 0, not all zero", self.weights)
        for key in ("k_sigma",):
            require(is_finite(getattr(self, key)) and getattr(self, key) > 0, key, "a number > 0", getattr(self, key))
        for key in ("min_area_m2", "merge_m", "water_texture", "water_min_area_m2", "smooth_sigma_px"):
            require(is_finite(getattr(self, key)) and getattr(self, key) >= 0, key, "a number >= 0", getattr(self, key))
        for key in ("morph_radius_px", "close_radius_px", "edge_px"):
            require(getattr(self, key) >= 0, key, "a whole number >= 0", getattr(self, key))
        for key in ("field_block", "classes"):
            require(getattr(self, key) >= 1, key, "a whole number >= 1", getattr(self, key))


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
