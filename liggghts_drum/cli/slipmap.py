"""``slipmap``: the slip map (its sweep, store and figures), ``--criterion`` (the fit of the transition
criteria) and ``--predict`` (a scene's regime from its inputs)."""

from __future__ import annotations

from .options import AccuracyOptions, PoolOptions, add_accuracy, add_allow_inaccurate, positive_int


def cmd_slipmap(args) -> int:
    from ..slipmap import command

    if args.ship and not args.criterion:
        from ..errors import InputError

        raise InputError("--ship", True, "only with --criterion")
    if args.criterion:
        from ..slipmap.criterion import command as criterion

        return criterion(args.sources, output=args.output, ship=args.ship)
    if args.predict:
        from ..slipmap.predict import command as predict

        return predict(args.predict)
    return command(
        args.sweep,
        output=args.output,
        quick=args.quick,
        store=args.store,
        no_store=args.no_store,
        publish_only=args.publish_only,
        reanalyse=args.reanalyse,
        **PoolOptions.from_args(args).keywords(),
        **AccuracyOptions.from_args(args).keywords(),
    )


def add_parser(sub) -> None:
    """Add ``slipmap`` to the subparsers ``sub``."""
    r = sub.add_parser(
        "slipmap", help="the slip map: wall-layer regime and wall mechanics over fill, mu, Froude number, shape"
    )
    r.add_argument("sweep", nargs="?", default=None, help="map sweep file (default: reference/slipmap/full.toml)")
    r.add_argument("-o", "--output", default=None, help="map folder = its sweep workspace (default: the file's)")
    r.add_argument("--quick", action="store_true", help="the quick map (reference/slipmap/quick.toml: small drum)")
    r.add_argument("-j", "--jobs", type=positive_int("--jobs"), default=None, help="points at a time")
    add_accuracy(r)
    r.add_argument("--dry-run", action="store_true", help="print the plan (model, why, predicted CPU h), run nothing")
    r.add_argument("--timeout-s", type=float, default=None, help="per-point time limit (it resumes later)")
    r.add_argument("--retry-failed", action="store_true", help="run failed points again")
    add_allow_inaccurate(r)
    r.add_argument(
        "--store",
        default=None,
        metavar="DIR",
        help="results store: each finished point's analysis, published as it finishes; a point published "
        "with the planned scene and model is done (default: reference/slipmap/results for the full map, "
        "none for other maps)",
    )
    r.add_argument("--no-store", action="store_true", help="keep the results in the workspace only")
    r.add_argument(
        "--publish-only",
        action="store_true",
        help="publish the finished points of the workspace -o into the store and re-render the map; runs nothing",
    )
    r.add_argument(
        "--reanalyse",
        action="store_true",
        help="with --publish-only: analyse the finished points again with this code (their dumps must be "
        "there) and publish them again, replacing their store entries",
    )
    r.add_argument(
        "--criterion",
        action="store_true",
        help="fit the transition criteria on the training points, test them on held-out points (-o DIR: "
        "criterion.csv, criterion.md, criterion.png, and the prediction from inputs: prediction.md, "
        "prediction.json); runs nothing",
    )
    r.add_argument(
        "--ship",
        action="store_true",
        help="with --criterion on the committed stores: also replace the shipped predictor "
        "(reference/slipmap/prediction.json, which --predict and the dry runs read); without it "
        "nothing outside -o is written",
    )
    r.add_argument(
        "--predict",
        metavar="SCENE",
        default=None,
        help="print the predicted regime of a scene file (no slip / wall-layer slip / bulk slide) from its "
        "inputs alone, with its probability and margin; flagged when outside the mapped range; runs nothing",
    )
    r.add_argument(
        "--from",
        dest="sources",
        action="append",
        default=None,
        metavar="DIR",
        help="--criterion's points: a results store or sweep workspace, repeatable (default: the committed "
        "stores and runs/slipmap)",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    r.set_defaults(func=cmd_slipmap)
