"""One post-processor for both engines: TVP, spin, θ, r_s, Nakagawa fits, wall slip, regime.

Entry points
------------
``DrumAnalysis(paths, *, rpm, drum_diameter_m, ...).run() -> AnalysisResults``
    The whole analysis in one pass over the frames; nothing written.
``AnalysisFolder(out_dir)`` (:mod:`.io`)
    The analysis folder's file names, and the one reader and writer of each file.
``analyze(paths, out_dir, *, rpm, drum_diameter_m, ...) -> dict``
    Compute and write (``profile.csv``, ``summary.json``, the other tables); no figures.

Modules: :mod:`.base` (AnalysisBase, geometry, block averaging), :mod:`.surface`,
:mod:`.steady`, :mod:`.profiles`, :mod:`.fits`, :mod:`.wall`, :mod:`.wallforce` (wall forces),
:mod:`.wall_arc` (the wall layer along the arc), :mod:`.cache` (what one pass keeps for the
averaging after the steady cut), :mod:`.pipeline` (:class:`DrumAnalysis`), :mod:`.io` (the files).
"""

from __future__ import annotations

from .base import AnalysisBase, DrumGeometry, Particles, Results, block_mean_error
from .fits import fit_nakagawa, nakagawa
from .io import PROFILE_COLUMNS, AnalysisFolder
from .pipeline import AnalysisResults, DrumAnalysis, analyze
from .steady import detect_steady, mser_cut
from .surface import free_surface_angle, surface_radius_from_counts
from .wall import REGIME_RULE, classify_regime, mellmann_mu_w_crit

__all__ = [
    "AnalysisBase",
    "AnalysisFolder",
    "AnalysisResults",
    "DrumAnalysis",
    "DrumGeometry",
    "Particles",
    "Results",
    "PROFILE_COLUMNS",
    "REGIME_RULE",
    "analyze",
    "block_mean_error",
    "classify_regime",
    "detect_steady",
    "fit_nakagawa",
    "free_surface_angle",
    "mellmann_mu_w_crit",
    "mser_cut",
    "nakagawa",
    "surface_radius_from_counts",
]
