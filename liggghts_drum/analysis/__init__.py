"""One post-processor for both engines: TVP, spin, θ, r_s, Nakagawa fits, wall slip, regime.

Entry points
------------
``analyze(paths, out_dir, *, rpm, drum_diameter_m, ...) -> dict``
    The whole analysis; writes ``profile.csv``, ``summary.json`` and figures.
``cli_analyze(args)``
    The ``python -m liggghts_drum analyze`` sub-command's action (its options:
    :func:`liggghts_drum.cli.analyze.add_analyze_arguments`).

Modules: :mod:`.base` (AnalysisBase, geometry, block averaging), :mod:`.surface`,
:mod:`.steady`, :mod:`.profiles`, :mod:`.fits`, :mod:`.wall`, :mod:`.wallforce` (wall forces),
:mod:`.wall_arc` (the wall layer along the arc), :mod:`.cache` (what one pass keeps for the
averaging after the steady cut), :mod:`.pipeline`.
"""

from __future__ import annotations

import argparse

from .base import AnalysisBase, DrumGeometry, Particles, Results, block_mean_error
from .fits import fit_nakagawa, nakagawa
from .pipeline import PROFILE_COLUMNS, analyze
from .steady import detect_steady, mser_cut
from .surface import free_surface_angle, surface_radius_from_counts
from .wall import REGIME_RULE, classify_regime, mellmann_mu_w_crit

__all__ = [
    "join_signed_values",
    "AnalysisBase",
    "DrumGeometry",
    "Particles",
    "Results",
    "PROFILE_COLUMNS",
    "REGIME_RULE",
    "analyze",
    "block_mean_error",
    "classify_regime",
    "cli_analyze",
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


def cli_analyze(args: argparse.Namespace) -> dict:
    """Run :func:`analyze` from the parsed ``analyze`` options (:mod:`liggghts_drum.cli.analyze`); the summary."""
    return analyze(
        args.dumps,
        args.output,
        rpm=args.rpm,
        drum_diameter_m=args.drum_diameter_m,
        band_m=args.band_m,
        axis=args.axis,
        gravity=args.gravity,
        particle_diameter_m=args.particle_diameter_m,
        n_blocks=args.blocks,
        wall_friction=args.wall_friction,
        require_steady=not args.allow_unsteady,
        plots=not args.no_plots,
        workers=args.workers,
    )
