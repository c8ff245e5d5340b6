"""One post-processor for both engines: TVP, spin, θ, r_s, Nakagawa fits, wall slip, regime.

Entry points
------------
``DrumAnalysis(paths, *, rpm, drum_diameter_m, ...).run() -> AnalysisResults``
    The whole analysis in one pass over the frames; nothing written.
``AnalysisFolder(out_dir)`` (:mod:`.io`)
    The analysis folder's file names, and the one reader and writer of each file.
``analyze(paths, out_dir, *, rpm, drum_diameter_m, ...) -> dict``
    Compute and write (``profile.csv``, ``summary.json``, the other tables); no figures.
``analysis_options(args)``
    The keywords the parsed ``python -m liggghts_drum analyze`` options give (its options:
    :func:`liggghts_drum.cli.analyze.add_analyze_arguments`).

Modules: :mod:`.base` (AnalysisBase, geometry, block averaging), :mod:`.surface`,
:mod:`.steady`, :mod:`.profiles`, :mod:`.fits`, :mod:`.wall`, :mod:`.wallforce` (wall forces),
:mod:`.wall_arc` (the wall layer along the arc), :mod:`.cache` (what one pass keeps for the
averaging after the steady cut), :mod:`.pipeline` (:class:`DrumAnalysis`), :mod:`.io` (the files).
"""

from __future__ import annotations

import argparse

from .base import AnalysisBase, DrumGeometry, Particles, Results, block_mean_error
from .fits import fit_nakagawa, nakagawa
from .io import PROFILE_COLUMNS, AnalysisFolder
from .pipeline import AnalysisResults, DrumAnalysis, analyze
from .steady import detect_steady, mser_cut
from .surface import free_surface_angle, surface_radius_from_counts
from .wall import REGIME_RULE, classify_regime, mellmann_mu_w_crit

__all__ = [
    "join_signed_values",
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
    "analysis_options",
    "detect_steady",
    "fit_nakagawa",
    "free_surface_angle",
    "mellmann_mu_w_crit",
    "mser_cut",
    "nakagawa",
    "surface_radius_from_counts",
]


_SIGNED_OPTIONS = ("--gravity", "--axis")


def join_signed_values(argv: list[str]) -> list[str]:
    """Rewrite ``--gravity -y`` as ``--gravity=-y`` (argparse would read ``-y`` as an option).

    Call on ``sys.argv[1:]`` before ``parse_args`` so that the form in the docs works.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if (
            a in _SIGNED_OPTIONS
            and i + 1 < len(argv)
            and argv[i + 1][:1] == "-"
            and argv[i + 1].lstrip("+-").lower() in ("x", "y", "z")
        ):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def analysis_options(args: argparse.Namespace) -> dict:
    """:class:`DrumAnalysis`'s options from the parsed ``analyze`` arguments (not the dumps).

    The arguments are :func:`liggghts_drum.cli.analyze.add_analyze_arguments`'s.
    """
    return dict(
        rpm=args.rpm,
        drum_diameter_m=args.drum_diameter_m,
        band_m=args.band_m,
        axis=args.axis,
        gravity=args.gravity,
        particle_diameter_m=args.particle_diameter_m,
        n_blocks=args.blocks,
        wall_friction=args.wall_friction,
        require_steady=not args.allow_unsteady,
        workers=args.workers,
    )
