"""Command line: argument parsing only; each subcommand calls one function.

Exit status: 0 success; 2 bad input or set-up (one line ``error: …`` on stderr, no traceback);
1 a failed simulation (the run folder and the log tail on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import DrumError, InputError, RunFailure


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments as one ``error:`` line with exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _positive_int(key: str):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or v < 1:
            raise argparse.ArgumentTypeError(f"{key}: {text!r} — a positive integer")
        return v
    return parse


def _load_scene(path: str, args) -> "Scene":  # noqa: F821
    from .scene import load
    scene = load(path)
    overrides = {}
    if getattr(args, "engine", None):
        overrides["engine.name"] = args.engine
    if getattr(args, "np", None):
        overrides["engine.np"] = args.np
    return scene.replace(**overrides) if overrides else scene


def cmd_render(args) -> int:
    from .deck.render import render
    scene = _load_scene(args.scene, args)
    paths = render(scene, args.output)
    for role, p in paths.items():
        print(f"{role}: {p}")
    return 0


def cmd_run(args) -> int:
    from .workflow import run_scene
    scene = _load_scene(args.scene, args)
    record = run_scene(scene, args.output, timeout_s=args.timeout_s, progress=not args.quiet,
                       analyze=not args.no_analysis)
    print(f"{record['status']}: {scene.name} in {args.output} "
          f"({record.get('particle_steps', 0):.3g} particle-steps, {record.get('wall_s', 0):.1f} s wall)")
    s = record.get("analysis_summary")
    if s:
        theta = s.get("angle_of_repose_deg")
        detail = f"angle of repose {theta:.1f} deg, " if isinstance(theta, (int, float)) else ""
        print(f"analysis: {Path(args.output) / 'analysis'} ({detail}regime: {s.get('regime')})"
              + (f"; {s['note']}" if s.get("note") else ""))
    return 0


def cmd_analyze(args) -> int:
    from .analysis import cli_analyze
    summary = cli_analyze(args)
    print(f"wrote {args.output}: angle of repose {summary.get('angle_of_repose_deg')}, regime {summary.get('regime')}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m liggghts_drum", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("render", help="write the LIGGGHTS deck and its files without running")
    r.add_argument("scene", help="scene TOML file")
    r.add_argument("-o", "--output", required=True, help="run folder to write")
    r.set_defaults(func=cmd_render)

    r = sub.add_parser("run", help="run a scene (LIGGGHTS or the numpy engine) and analyse it")
    r.add_argument("scene", help="scene TOML file")
    r.add_argument("-o", "--output", required=True, help="run folder (re-running resumes)")
    r.add_argument("--np", type=_positive_int("--np"), default=None, help="MPI ranks for LIGGGHTS")
    r.add_argument("--engine", choices=["liggghts", "numpy"], default=None, help="override engine.name")
    r.add_argument("--timeout-s", type=float, default=None, help="stop after this many seconds (resumable)")
    r.add_argument("--no-analysis", action="store_true", help="skip the analysis at the end")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=cmd_run)

    r = sub.add_parser("analyze", help="TVP, spin, angle of repose, fits and wall slip from dump files")
    from .analysis import add_analyze_arguments
    add_analyze_arguments(r)
    r.set_defaults(func=cmd_analyze)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except RunFailure as exc:
        print(exc.details(), file=sys.stderr)
        return exc.exit_status
    except DrumError as exc:
        print(exc.one_line(), file=sys.stderr)
        return exc.exit_status
    except KeyboardInterrupt:
        print("error: interrupted; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
