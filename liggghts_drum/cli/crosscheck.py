"""``crosscheck``: LIGGGHTS, the numpy engine and closed forms against each other."""

from __future__ import annotations


def cmd_crosscheck(args) -> int:
    from ..crosscheck import command

    return command(args.output, quick=args.quick, levels=args.level)


def add_parser(sub) -> None:
    """Add ``crosscheck`` to the subparsers ``sub``."""
    r = sub.add_parser("crosscheck", help="cross-validate LIGGGHTS, the numpy engine and closed forms")
    r.add_argument("-o", "--output", default="crosscheck", help="folder for crosscheck.json and figures")
    r.add_argument("--quick", action="store_true", help="the small CI set (a few minutes)")
    r.add_argument(
        "--level",
        type=int,
        action="append",
        choices=[1, 2, 3, 4],
        default=None,
        help="run only this level (repeatable; 4 = stability)",
    )
    r.set_defaults(func=cmd_crosscheck)
