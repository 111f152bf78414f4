"""Step 3 of the paper: change detection between two epochs' DOMs.

``coreg`` puts the after DOM on the before DOM, ``methods`` computes the change magnitude D
(the paper's multi-band difference, or IR-MAD), ``masks`` says what is analysed,
``thresholds`` finds the level of D that means change, ``regions`` turns the mask into
regions in bounded memory, ``outputs`` writes the colours and the region list, ``detect`` runs
the step and the re-threshold.
"""

from .detect import apply_threshold, check_options, detect_changes
from .methods import METHODS, fit_irmad, fuse_difference
from .options import ChangeOptions, ChangeResult, Region
from .outputs import CLASS_COLOURS, colour_lut, palette, write_regions
from .thresholds import AUTO, THRESHOLDS, otsu_threshold

__all__ = ["AUTO", "CLASS_COLOURS", "METHODS", "THRESHOLDS", "ChangeOptions", "ChangeResult", "Region",
           "apply_threshold", "check_options", "colour_lut", "detect_changes", "fit_irmad", "fuse_difference",
           "otsu_threshold", "palette", "write_regions"]
