"""Content checks of ``waterway-inspect``'s inputs, before any work starts: a run folder's JSON
and CSV files have the shape the report and review read, and a survey folder's geometry holds.

Kept apart from the option types and path checks (``cli_args``, which calls these from
``check_paths``); it imports only ``cli_output`` of the CLI modules.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from .cli_output import say
from .core.errors import InputError, WaterwayError, WaterwayWarning
from .core.runfolder import EPOCHS, RunFolder

# --- run folders: the core's readers check every file the report and review read ---

def check_run_folder(run_dir: str | Path, review: str | Path | None = None) -> None:
    """A run folder's ``run.json``, ``changes.csv``, residual tables, review file and (with a
    review) ``changes.geojson`` have the shape the report reads (the core's readers,
    :mod:`~.core.runfiles`); raises :class:`InputError` naming the file and the field."""
    from .core.deliver.review import load_reviews
    from .core.runfiles import read_region_features, read_residual_rows

    d = Path(run_dir)
    folder = RunFolder(d)
    if not d.is_dir():
        raise InputError("not a run folder (no such folder)", d)
    folder.load_run()
    folder.region_rows()
    for epoch in EPOCHS:
        if folder.residuals(epoch).exists():
            read_residual_rows(folder.residuals(epoch))
    review_path = Path(review) if review else folder.review_json
    if review_path.exists():
        load_reviews(review_path)
        read_region_features(folder.changes_geojson)


def check_survey_folder(folder: str | Path, crs: str | None = None, pos: str | None = None,
                        ground: float | None = None, camera: str | None = None) -> None:
    """Read a survey (metadata, or the POS table given) and check its geometry. Its warnings are
    shown only when it fails: otherwise the step that reads it again shows them."""
    from .core.georef.blocks import make_ground
    from .core.georef.intake import check_geometry
    from .core.survey.reader import read_survey

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", WaterwayWarning)
        try:
            survey = read_survey(folder, pos_csv=pos, ground_z=ground, camera=camera,
                                 crs_epsg=int(crs.removeprefix("EPSG:")) if crs else None)
            poses = survey.poses()
            check_geometry(survey, poses, make_ground(survey, ground, None, poses))
            return
        except WaterwayError as exc:
            failure = exc
    for w in caught:
        if issubclass(w.category, WaterwayWarning):
            say(f"warning: {w.message}")
    raise failure
