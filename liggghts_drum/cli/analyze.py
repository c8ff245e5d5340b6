"""``analyze`` (dump files without a run folder) and ``convert-dumps`` (dump files in another format).

Their options are defined here, as every command's are; :func:`analysis_options` turns the parsed
``analyze`` options into the analysis' keywords, and :func:`join_signed_values` lets ``--gravity -y``
be written as in the docs. Both live here, not in the analysis package, so that parsing a command
line imports no numpy, scipy or pandas (every CLI process pays that import otherwise).
"""

from __future__ import annotations

import argparse

from .. import layout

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


def cmd_analyze(args) -> int:
    from .. import __version__
    from ..workflow import analyze_dumps

    # dumps without a run folder: the package version is all that is known of what made the summary
    summary = analyze_dumps(
        args.dumps,
        args.output,
        plots=not args.no_plots,
        amend=lambda s: {**s, "liggghts_drum_version": __version__},
        **analysis_options(args),
    )
    screen = summary.get("dump_screen") or {}
    # what was left out is said here too, not only in the log and summary.json
    skipped = [
        f"{n} {what}"
        for n, what in (
            (screen.get("n_files_without_frames"), "file(s) without a frame"),
            (screen.get("n_zero_atom_frames"), "zero-atom frame(s)"),
        )
        if n
    ]
    print(
        f"wrote {args.output}: angle of repose {summary.get('angle_of_repose_deg')}, regime {summary.get('regime')}"
        + (f"; skipped {', '.join(skipped)}" if skipped else "")
    )
    return 0


def cmd_convert(args) -> int:
    from ..convert import convert_dumps

    r = convert_dumps(args.dumps, args.output, to=args.to, columns=args.columns, axis=args.axis, force=args.force)
    print(f"converted {r['files']} file(s), {r['frames']} frames: {r['bytes_in']:,} -> {r['bytes_out']:,} bytes")
    return 0


def _band(text: str):
    if str(text).lower() in ("all", "none", "whole"):
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: a length in metres or 'all'") from None


def add_analyze_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``analyze`` sub-command's arguments to ``parser``."""
    parser.add_argument(
        "dumps",
        nargs="+",
        metavar="DUMP",
        help=f"dump file(s), glob(s) or a folder of dumps (a run's {layout.DUMPS_DIR}/), .gz allowed",
    )
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--rpm", type=float, required=True, help="drum speed, > 0 counter-clockwise seen from +axis")
    parser.add_argument("--drum-diameter-m", type=float, required=True, metavar="D")
    parser.add_argument(
        "--band-m",
        type=_band,
        default=0.100,
        metavar="B",
        help="central axial band in m (default 0.100; 'all' = whole length; "
        "a periodic axis always uses its whole length)",
    )
    parser.add_argument("--axis", default="z", choices=["x", "y", "z"], help="drum axis (default z)")
    parser.add_argument(
        "--gravity",
        default="-y",
        help="gravity direction (default -y; write --gravity=-y, or call join_signed_values on argv first)",
    )
    parser.add_argument(
        "--particle-diameter-m", type=float, default=None, help="only for dumps without a radius column"
    )
    parser.add_argument("--blocks", type=int, default=10, help="blocks for block-averaged errors (default 10)")
    parser.add_argument(
        "--wall-friction",
        type=float,
        default=None,
        help="wall friction of the run, compared with Mellmann's critical value",
    )
    parser.add_argument(
        "--allow-unsteady", action="store_true", help="average a run that did not reach a steady state anyway (flagged)"
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.add_argument("--workers", type=int, default=None, help="parser processes (default: parse in this process)")
    return parser


def add_convert_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``convert-dumps`` sub-command's options."""
    parser.add_argument("dumps", nargs="+", help="dump files or globs (text, .gz or binary; found by content)")
    parser.add_argument("-o", "--output", required=True, help="folder for the converted files")
    parser.add_argument(
        "--to",
        default="bin",
        help="bin (compressed binary, lossless, 0.3-0.4 of a LIGGGHTS text dump; default), liggghts-bin "
        "(LIGGGHTS 3.8's own binary layout, as large as text) or text (%%.17g)",
    )
    parser.add_argument(
        "--columns", default="all", help="all (default) or analysis (only what analyze reads: smaller files)"
    )
    parser.add_argument("--axis", default="z", help="drum axis, for --columns analysis (default z)")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")


def add_parser(sub) -> None:
    """Add ``analyze``, ``convert-dumps`` to the subparsers ``sub``."""
    r = sub.add_parser("analyze", help="TVP, spin, angle of repose, fits and wall slip from dump files")
    add_analyze_arguments(r)
    r.set_defaults(func=cmd_analyze)

    r = sub.add_parser(
        "convert-dumps", help="rewrite dumps as compressed binary (small, fast to analyse), LIGGGHTS binary or text"
    )
    add_convert_arguments(r)
    r.set_defaults(func=cmd_convert)
