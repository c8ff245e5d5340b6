"""Model selection moved below the sweep layer: :mod:`liggghts_drum.selection` (names kept here)."""

from ..selection import (  # noqa: F401 - the public names, importable from here as before
    SELECTABLE,
    STUDY_FILE,
    choose_model,
    default_studies,
    load_study,
    scene_kind,
)
