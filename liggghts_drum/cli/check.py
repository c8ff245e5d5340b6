"""``check``: results against the paper's numbers."""

from __future__ import annotations


def cmd_check(args) -> int:
    from ..campaign.results import store_results
    from ..check import command

    return command(args.results, values=args.values, paper=args.paper, show=args.show, published=store_results)


def add_parser(sub) -> None:
    """Add ``check`` to the subparsers ``sub``."""
    r = sub.add_parser("check", help="compare results with the paper's numbers (reference/third2010/values.toml)")
    r.add_argument(
        "results", nargs="?", default="runs", help="a sweep workspace or a folder of run folders (default: runs)"
    )
    r.add_argument("--values", default=None, help="claims file (default: reference/third2010/values.toml)")
    r.add_argument(
        "--paper", default=None, help="sweep file naming the claims' scenes (default: reference/third2010/paper.toml)"
    )
    r.add_argument(
        "--show",
        choices=["all", "run", "fail"],
        default="all",
        help="rows to print: all (default), only the checked ones, only failures",
    )
    r.set_defaults(func=cmd_check)
