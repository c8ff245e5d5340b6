"""``reproduce``: a paper's simulations with adequate models, its results store, claims and report."""

from __future__ import annotations

from .options import PoolOptions, SlurmOptions, add_slurm, add_studies, add_vtk, fraction, positive_int


def ranks_or_auto(text: str) -> int | str:
    """``--np``: a positive number of ranks, or ``auto``."""
    return "auto" if text.strip().lower() == "auto" else positive_int("--np")(text)


def cmd_reproduce(args) -> int:
    from ..campaign.reproduce import command

    status = command(
        args.paper_dir,
        output=args.output,
        store=args.store,
        full=args.full,
        fraction=args.adequacy_fraction,
        np=args.np,
        budget_cpu_h=args.budget_cpu_h,
        report_only=args.report_only,
        report_dir=args.report_dir,
        launcher=args.launcher,
        slurm=SlurmOptions.from_args(args).keywords(),
        adopt_runs=tuple(args.adopt),
        only=tuple(args.point),
        rule=args.adequacy_rule,
        **PoolOptions.from_args(args).keywords(),
    )
    if not (args.dry_run or args.report_only):
        _paraview_tree(args.output, args.vtk)
    return status


def _paraview_tree(folder, vtk: bool) -> None:
    """``--vtk`` of sweep and reproduce: the ParaView series of every finished run in ``folder``."""
    if vtk:
        from ..paraview import describe, write_tree

        for r in write_tree(folder):
            print(describe(r))


def add_parser(sub) -> None:
    """Add ``reproduce`` to the subparsers ``sub``."""
    r = sub.add_parser(
        "reproduce",
        help="run every simulation of a paper with adequate models, keep the results, "
        "decide every claim and write the report (resumable)",
    )
    r.add_argument(
        "paper_dir",
        nargs="?",
        default=None,
        help="paper folder with paper.toml, values.toml, results/ (default: reference/third2010)",
    )
    r.add_argument("-o", "--output", default="runs/third2010", help="campaign workspace (default: runs/third2010)")
    r.add_argument("--store", default=None, help="results store (default: PAPER_DIR/results; commit it)")
    r.add_argument("--full", action="store_true", help="run every point exactly as written")
    r.add_argument(
        "--adequacy-fraction",
        type=fraction,
        default=1 / 3,
        metavar="F",
        help="a reduced model is adequate for a claim when its measured |bias| + error <= F x the "
        "claim's tolerance (default 1/3)",
    )
    r.add_argument(
        "--adequacy-rule",
        choices=["twins", "pooled"],
        default="twins",
        help="how a reduced model's bias is bounded: twins (default), its family study's max |bias| + error; "
        "pooled, for the gradient ratio and the negative spin the slice's bias over every measured drum "
        "(held-out coverage: benchmarks/results/issue26_bias_rule.md), the twins' plan printed beside it",
    )
    r.add_argument("-j", "--jobs", type=positive_int("--jobs"), default=None, help="points at a time")
    r.add_argument(
        "--np",
        type=ranks_or_auto,
        default="auto",
        metavar="N|auto",
        help="MPI ranks per LIGGGHTS sphere point; auto (default): two ranks only for a point that would "
        "otherwise run alone on an idle core at the end, and none when the machine is loaded",
    )
    r.add_argument("--budget-cpu-h", type=float, default=None, help="start no point past this predicted CPU time")
    r.add_argument("--timeout-s", type=float, default=None, help="per-point time limit (it resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed points again")
    r.add_argument("--launcher", choices=["local", "slurm"], default="local", help="run here or write sbatch files")
    add_slurm(r)
    r.add_argument("--dry-run", action="store_true", help="print the plan (model and cost per point), run nothing")
    r.add_argument("--report-only", action="store_true", help="decide the claims and write the report from the store")
    r.add_argument("--report-dir", default=None, help="also write the report here (the committed copy: docs/third2010)")
    r.add_argument(
        "--adopt",
        action="append",
        default=[],
        metavar="RUN_DIR",
        help="publish a finished run made elsewhere (e.g. a family study's reference) as its point",
    )
    r.add_argument(
        "--point",
        action="append",
        default=[],
        metavar="NAME",
        help="run only this point of the plan (repeatable; the report covers the whole store)",
    )
    add_vtk(r, default=False)
    add_studies(r)
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=cmd_reproduce)
