"""``tradeoff`` (one scene's speed against accuracy study) and ``transfer`` (the study over drums of other groups)."""

from __future__ import annotations

from .options import PoolOptions, positive_int


def cmd_tradeoff(args) -> int:
    from ..tradeoff import command

    return command(
        args.scene,
        output=args.output,
        quick=args.quick,
        budget_cpu_s=args.budget_cpu_s,
        design=args.design,
        adopt_runs=tuple(args.adopt),
        publish_to=args.publish,
        **PoolOptions.from_args(args).keywords(),
    )


def cmd_transfer(args) -> int:
    from ..tradeoff.transfer import command

    return command(run_points=args.run, jobs=args.jobs, names=args.names, output=args.output)


def add_parser(sub) -> None:
    """Add ``tradeoff``, ``transfer`` to the subparsers ``sub``."""
    r = sub.add_parser(
        "tradeoff", help="speed against accuracy: each knob's cost and error against a converged reference (resumable)"
    )
    r.add_argument("scene", nargs="?", default=None, help="scene TOML (default: the base case)")
    r.add_argument("-o", "--output", default=None, help="study folder (default: runs/tradeoff_<name>[_quick])")
    r.add_argument("--quick", action="store_true", help="the quick subset of knobs (docs/tradeoff.md)")
    r.add_argument(
        "--design",
        choices=["quick", "base", "slip", "family", "transfer", "full"],
        default=None,
        help="preset of knobs (default: quick with --quick, else full; base: the 100 mm base case "
        "sized for one session; slip: the same for the f = 26 %% slipping case; family: the "
        "campaign's reduced model against the scene as written, at two seeds; transfer: family plus "
        "dt = t_col/10 alone, a point of the transfer study)",
    )
    r.add_argument(
        "-j",
        "--jobs",
        type=positive_int("--jobs"),
        default=1,
        help="variants run at once (reference first, then cheapest first)",
    )
    r.add_argument(
        "--adopt",
        action="append",
        default=[],
        metavar="RUN_DIR",
        help="a finished run of one of the study's scenes to take as its point (hard-linked)",
    )
    r.add_argument("--budget-cpu-s", type=float, default=None, help="start no variant after this many CPU s")
    r.add_argument("--timeout-s", type=float, default=None, help="per-variant time limit (it resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed variants again")
    r.add_argument("--dry-run", action="store_true", help="list the variants and their status, run nothing")
    r.add_argument(
        "--publish",
        default=None,
        metavar="DIR",
        help="when every variant is done, copy the study (table, charts, tradeoff.json, each variant's "
        "analysis) to DIR, e.g. docs/tradeoff/<family>",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    r.set_defaults(func=cmd_tradeoff)

    r = sub.add_parser(
        "transfer",
        help="the transfer study: the reduced model against the scene as written over drums of other "
        "groups; fit and validate the bias model (docs/tradeoff.md § Evidence that transfers)",
    )
    r.add_argument("--run", action="store_true", help="study every point not yet published first (resumable)")
    r.add_argument("--names", default=None, metavar="A,B", help="only these points (reference/transfer/points.toml)")
    r.add_argument("-j", "--jobs", type=positive_int("--jobs"), default=1, help="variants of a point run at once")
    r.add_argument(
        "-o", "--output", default=None, help="report folder (default: docs/tradeoff/transfer: model.json, transfer.md)"
    )
    r.set_defaults(func=cmd_transfer)
