"""The transfer study: does the reduced model's bias carry over to drums nobody studied?

``python -m liggghts_drum transfer [--run] [-j J] [--names A,B] [-o DIR]``

Each point of ``reference/transfer/points.toml`` is a scene built from its groups
(:func:`liggghts_drum.groups.scene_of`), studied as a family study (the campaign's reduced model, a
10 d_p periodic slice at dt = t_col/10, against the scene as written at two seeds) and published into
``docs/tradeoff/transfer/<point>/`` the moment it finishes, in the form every study has. The bias
model (:mod:`liggghts_drum.biasmodel`) is fitted on the ``fit`` points and the paper's family studies,
and validated by nested leave-one-out and on the ``test`` points; :func:`report` writes the model,
its validation and one figure of the bias against each group.

Compute (:func:`evaluate`) is apart from writing (:func:`report`), which only reads its result.
"""

from __future__ import annotations

import json
import logging
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .. import biasmodel, data, groups
from ..errors import InputError
from ..io import write_json
from ..scene import Scene, dumps_toml, load
from ..selection import load_study
from .report import portable
from .study import POINTS, REFERENCE, point_folder

log = logging.getLogger(__name__)

#: The paper's Froude number (10 rpm in the 100 mm drum), the default of a point.
PAPER_FROUDE = 0.00559
DEFAULTS = {"froude": PAPER_FROUDE, "fill": 0.30}
#: The design of a point: the family study plus dt = t_col/10 alone (each knob's bias apart).
DESIGN = "transfer"
MODEL_FILE = "model.json"
VALIDATION_FILE = "validation.csv"
PAGE = "transfer.md"


@dataclass(frozen=True)
class PointSpec:
    """One point of the study: its name, role (fit | test) and the groups it sets."""

    name: str
    role: str
    given: dict

    def scene(self) -> Scene:
        return groups.scene_of(self.name, **{**DEFAULTS, **self.given})


def spec(path: str | Path | None = None) -> list[PointSpec]:
    """The study's points, in file order (default file: :func:`liggghts_drum.data.transfer_points`)."""
    p = Path(path) if path else data.transfer_points()
    try:
        raw = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError("transfer points", str(p), f"a readable TOML file ({exc})") from None
    out = []
    for name, entry in (raw.get("points") or {}).items():
        entry = dict(entry)
        role = entry.pop("role", "fit")
        if role not in biasmodel.ROLES:
            raise InputError(f"points.{name}.role", role, " or ".join(biasmodel.ROLES))
        out.append(PointSpec(name, role, entry))
    return out


def scene_file(name: str) -> Path:
    """The committed scene of point ``name`` (``reference/transfer/scenes/<name>.toml``)."""
    return data.transfer_points().parent / "scenes" / f"{name}.toml"


def published(name: str) -> Path:
    """Where point ``name``'s study is published (``docs/tradeoff/transfer/<name>``)."""
    return data.studies_dir() / data.TRANSFER / name


def write_scenes(points: list[PointSpec]) -> list[Path]:
    """Write each point's scene file (what ``tradeoff`` runs); a changed scene is refused, never rewritten."""
    out = []
    for pt in points:
        f = scene_file(pt.name)
        text = dumps_toml(pt.scene())
        if f.exists() and load(f).digest() != pt.scene().digest():
            raise InputError(
                f"points.{pt.name}",
                str(f),
                "the committed scene of this point (its groups changed: give it a new name)",
            )
        if not f.exists():
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text(text)
        out.append(f)
    return out


def ensure_groups(study_file: str | Path, role: str | None = None) -> bool:
    """Give a published study its ``groups`` (from its reference point's scene) if it has none.

    Studies published before the groups were recorded (the paper's family studies) get them from
    ``points/reference/scene.toml``, whose digest must be the study's. Returns True when it wrote.
    """
    f = Path(study_file)
    study = json.loads(f.read_text())
    if "groups" in study and study.get("transfer_role") == role:
        return False
    scene = load(f.parent / POINTS / point_folder(REFERENCE) / "scene.toml")
    if scene.digest() != study.get("scene_digest"):
        raise InputError(str(f), scene.digest(), f"the study's reference scene (digest {study.get('scene_digest')})")
    study.setdefault("groups", groups.of_scene(scene))
    if role:  # a transfer point; the paper's family studies stay family evidence (no role)
        study["transfer_role"] = role
    write_json(f, study)
    return True


def run(points: list[PointSpec], *, jobs: int = 1, workspace: str | Path = "runs/transfer") -> dict[str, int]:
    """Study every point not yet published (each resumable; published as it finishes). Returns exit codes."""
    from .cli import command as tradeoff
    from .study import DESIGNS, build_variants

    write_scenes(points)
    codes = {}
    for pt in points:
        f = published(pt.name) / data.STUDY_FILE
        wanted = {v.name for v in build_variants(pt.scene(), DESIGNS[DESIGN])}
        if f.exists() and wanted <= {r.get("variant") for r in json.loads(f.read_text()).get("rows", [])}:
            continue  # published with every variant (a family-design point gets its dt_1/10 added)
        log.info("transfer: studying %s (%s)", pt.name, pt.role)
        # what is published already is adopted (run folders do not outlive a machine): only the
        # missing variants run, e.g. dt_1/10 of a point studied with the family design
        points_dir = published(pt.name) / "points"
        adopt = tuple(str(p) for p in sorted(points_dir.glob("*")) if (p / "record.json").exists())
        codes[pt.name] = tradeoff(
            str(scene_file(pt.name)),
            output=str(Path(workspace) / pt.name),
            design=DESIGN,
            jobs=jobs,
            publish_to=str(published(pt.name)),
            quiet=True,
            transfer_role=pt.role,
            adopt_runs=adopt,
        )
        if (published(pt.name) / data.STUDY_FILE).exists():
            ensure_groups(published(pt.name) / data.STUDY_FILE, pt.role)
    return codes


# --- compute --------------------------------------------------------------------------------------------


@dataclass
class KnobEvaluation:
    """One reduced model's bias model, its points, its validation and its held-out test points."""

    name: str
    model: biasmodel.BiasModel
    points: list[biasmodel.Point]
    loo: dict[str, list[dict]] = field(default_factory=dict)
    test: dict[str, list[dict]] = field(default_factory=dict)


@dataclass
class Evaluation:
    """Every knob of :data:`liggghts_drum.biasmodel.KNOBS`, evaluated on the same studies."""

    knobs: dict[str, KnobEvaluation] = field(default_factory=dict)

    @staticmethod
    def coverage(rows: list[dict], inside_only: bool = False) -> tuple[int, int]:
        """``(covered, counted)``; ``inside_only``: the rows inside the others' range (where selection speaks)."""
        rows = [r for r in rows if r.get("inside", True) or not inside_only]
        return sum(1 for r in rows if r["covered"]), len(rows)


def evaluate(studies: list[dict] | None = None) -> Evaluation:
    """Per knob: fit on the ``fit`` points, validate (nested leave-one-out) and predict the ``test`` points."""
    studies = [load_study(f) for f in data.study_files()] if studies is None else studies
    ev = Evaluation()
    for name, knob in biasmodel.KNOBS.items():
        pts = biasmodel.points_of(studies, knob)
        model = biasmodel.BiasModel.from_studies(studies, knob)
        k = ev.knobs[name] = KnobEvaluation(name, model, pts)
        fitting = [p for p in pts if p.role == "fit"]
        for q in biasmodel.QUANTITIES:
            k.loo[q] = biasmodel.validate(fitting, q)
            f = model.fits.get(q)
            k.test[q] = [
                {**biasmodel.held_out(f, p, q), "outside": model.outside(p.groups)}
                for p in pts
                if p.role == "test" and q in p.bias and f is not None
            ]
    return ev


# --- writing (reads an Evaluation only) -------------------------------------------------------------------

LABELS = {
    "tvp_bias_rel": "TVP RMS bias / ωR (noise out)",
    "summary.angle_of_repose_deg": "θ bias (°)",
    "summary.wall.velocity_ratio": "wall velocity ratio bias",
    "summary.wall.spin_over_omega": "wall spin bias / Ω",
    "summary.fill_level": "fill bias",
}
PANEL_GROUPS = ("d_over_dp", "length_over_dp", "froude", "fill", "mu_p", "mu_w", "lifters", "clump")
LOG_GROUPS = ("d_over_dp", "length_over_dp", "froude")


def figure(ev: KnobEvaluation, out_dir: str | Path) -> list[Path]:
    """Bias of each quantity against each group: measured points (fit filled, test open) with their
    errors, and the model's prediction along that group with the other groups at the fitting set's
    medians (line) and its 90 % interval (band)."""
    import numpy as np

    from .. import figstyle as fs

    qs = [q for q in biasmodel.QUANTITIES if q in ev.model.fits]
    fig, axes = fs.subplots(len(qs), len(PANEL_GROUPS), figsize=(2.3 * len(PANEL_GROUPS), 2.1 * len(qs)), squeeze=False)
    fit_pts = [p for p in ev.points if p.role == "fit"]
    median = {g: float(np.median([p.groups[g] for p in fit_pts])) for g in groups.GROUPS}
    rng = ev.model.ranges()
    for i, q in enumerate(qs):
        for j, g in enumerate(PANEL_GROUPS):
            ax = axes[i][j]
            lo, hi = rng.get(g, (0.0, 1.0))
            xs = np.geomspace(lo, hi, 40) if g in LOG_GROUPS and lo > 0 else np.linspace(lo, hi, 40)
            if g in ("lifters", "clump"):
                xs = np.array([0.0, 1.0])
            preds = [ev.model.predict({**median, g: float(x)})[q] for x in xs]
            ax.fill_between(xs, [p.lo for p in preds], [p.hi for p in preds], color="C0", alpha=0.15, lw=0)
            ax.plot(xs, [p.mean for p in preds], color="C0", lw=1)
            for p in ev.points:
                if q not in p.bias:
                    continue
                b, s = p.bias[q]
                filled = p.role == "fit"
                ax.errorbar(
                    p.groups[g],
                    b,
                    yerr=s if math.isfinite(s) else None,
                    fmt="o" if filled else "s",
                    ms=3.5,
                    color="black" if filled else "tab:red",
                    mfc="black" if filled else "none",
                    lw=0.7,
                )
            ax.axhline(0.0, color="0.6", lw=0.5)
            if g in LOG_GROUPS:
                from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

                ax.set_xscale("log")
                ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
                ax.xaxis.set_major_formatter(ScalarFormatter())
                ax.xaxis.set_minor_formatter(NullFormatter())
            if i == len(qs) - 1:
                ax.set_xlabel(g.replace("_", " "))
            if j == 0:
                ax.set_ylabel(LABELS.get(q, q), fontsize=7)
            ax.tick_params(labelsize=6)
    fig.suptitle(
        f"{ev.name}: bias of {_knob_label(ev.model.knob)} against the scene as written\n"
        "black: fitted points, red squares: held-out test points (± measurement error); line and band: "
        "the model along each group, the others at the fitting set's median "
        f"({int(100 * biasmodel.CONFIDENCE)} % interval)",
        fontsize=8,
        y=1.0,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return fs.save(fig, Path(out_dir) / "figures" / f"transfer_bias_{ev.name.replace('/', '_')}")


def _knob_label(k: dict) -> str:
    dt = f"dt = t_col/{1 / k['dt_fraction']:.0f}"
    return f"a {k['slice_dp']:g} d_p periodic slice at {dt}" if "slice_dp" in k else f"{dt} at full length"


def markdown(ev: Evaluation) -> str:
    """Each knob's model, its validation and the test points as a Markdown page (numbers only from ``ev``)."""
    lines = [
        "# Transfer of the reduced models: the bias models",
        "",
        "Written by `python -m liggghts_drum transfer` from the published studies; see docs/tradeoff.md "
        "§ Evidence that transfers. Coverage: how often the measured bias of a point the model was not "
        f"fitted on lies in its {int(100 * biasmodel.CONFIDENCE)} % interval (widened by the point's own error).",
    ]
    for k in ev.knobs.values():
        m = k.model
        lines += [
            "",
            f"## {k.name}: {_knob_label(m.knob)}",
            "",
            f"Fitting set ({len(m.points)} points): " + (", ".join(p.name for p in m.points) or "none") + ".",
            "Test set (held out of every fit): "
            + (", ".join(p.name for p in k.points if p.role == "test") or "none yet")
            + ".",
            "",
            "| quantity | features | τ | widening | n | leave-one-out coverage: inside the range (all) "
            "| test coverage |",
            "|---|---|---|---|---|---|---|",
        ]
        for q in biasmodel.QUANTITIES:
            f = m.fits.get(q)
            if f is None:
                continue
            c, n = ev.coverage(k.loo.get(q, []))
            ci, ni = ev.coverage(k.loo.get(q, []), inside_only=True)
            tc, tn = ev.coverage(k.test.get(q, []))
            lines.append(
                f"| {LABELS.get(q, q)} | {' + '.join(('1',) + f.form)} | {f.tau:.3g} | {f.scale:.2f} | {f.n} | "
                f"{ci}/{ni} ({c}/{n}) | " + (f"{tc}/{tn}" if tn else "—") + " |"
            )
        if m.points:
            lines += ["", "Ranges the model is trusted in (measured over the fitting set):", ""]
            lines += [f"- {g}: {lo:.4g} .. {hi:.4g}" for g, (lo, hi) in m.ranges().items()]
        for kind, table in (("Leave-one-out", k.loo), ("Test points", k.test)):
            for q in biasmodel.QUANTITIES:
                rows = table.get(q) or []
                if not rows:
                    continue
                lines += [
                    "",
                    f"### {k.name}, {kind.lower()}: {LABELS.get(q, q)}",
                    "",
                    "| point | measured | predicted ± 90 % | covered |",
                    "|---|---|---|---|",
                ]
                for r in rows:
                    where = "" if r.get("inside", True) else " (outside the others' range)"
                    lines.append(
                        f"| {r['point']}{where} | {r['measured']:.4g} ± {r['measured_err']:.2g} | "
                        f"{r['predicted']:.4g} ± {r['half_width']:.2g} | {'yes' if r['covered'] else '**no**'} |"
                    )
    return "\n".join(lines) + "\n"


def report(ev: Evaluation, out_dir: str | Path | None = None) -> list[Path]:
    """``model.json`` (per knob), ``validation.csv``, ``transfer.md`` and a figure per knob into ``out_dir``."""
    import csv

    out = Path(out_dir) if out_dir else data.studies_dir() / data.TRANSFER
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "confidence": biasmodel.CONFIDENCE,
        "knobs": {
            name: {
                **k.model.to_dict(),
                "sources": [portable(Path(p.source)) for p in k.model.points],
                "validation": {
                    q: {"leave_one_out": k.loo.get(q, []), "test": k.test.get(q, [])} for q in biasmodel.QUANTITIES
                },
            }
            for name, k in ev.knobs.items()
        },
    }
    write_json(out / MODEL_FILE, doc)
    with open(out / VALIDATION_FILE, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["knob", "quantity", "set", "point", "measured", "measured_err", "predicted", "half_width", "covered"]
        )
        for name, k in ev.knobs.items():
            for q in biasmodel.QUANTITIES:
                for kind, rows in (("leave_one_out", k.loo.get(q, [])), ("test", k.test.get(q, []))):
                    for r in rows:
                        w.writerow(
                            [
                                name,
                                q,
                                kind,
                                r["point"],
                                r["measured"],
                                r["measured_err"],
                                r["predicted"],
                                r["half_width"],
                                r["covered"],
                            ]
                        )
    (out / PAGE).write_text(markdown(ev))
    figs = [f for k in ev.knobs.values() if k.model.fits for f in figure(k, out)]
    return [out / MODEL_FILE, out / VALIDATION_FILE, out / PAGE, *figs]


def command(*, run_points: bool = False, jobs: int = 1, names: str | None = None, output: str | None = None) -> int:
    """``transfer``: optionally study the missing points, then fit, validate and write the report."""
    points = spec()
    if names:
        wanted = {n.strip() for n in names.split(",") if n.strip()}
        unknown = wanted - {p.name for p in points}
        if unknown:
            raise InputError("--names", ",".join(sorted(unknown)), "point names of " + str(data.transfer_points()))
        points = [p for p in points if p.name in wanted]
    if run_points:
        codes = run(points, jobs=jobs)
        bad = {n: c for n, c in codes.items() if c}
        for n, c in bad.items():
            log.warning("transfer: %s ended with status %d (run again to resume)", n, c)
    for pt in spec():  # points published by a plain `tradeoff --publish` get their groups and role
        f = published(pt.name) / data.STUDY_FILE
        if f.exists() and ensure_groups(f, pt.role):
            log.info("transfer: %s given its groups and role %s", f, pt.role)
    ev = evaluate()
    for f in report(ev, output):
        log.info("wrote %s", f)
    for name, k in ev.knobs.items():
        for q in biasmodel.QUANTITIES:
            c, n = ev.coverage(k.loo.get(q, []))
            ci, ni = ev.coverage(k.loo.get(q, []), inside_only=True)
            if n:
                print(
                    f"{name}: {LABELS.get(q, q)}: leave-one-out coverage {ci}/{ni} inside the range, {c}/{n} "
                    f"with the extrapolations, at {int(100 * biasmodel.CONFIDENCE)} %"
                )
    return 0


__all__ = ["Evaluation", "KnobEvaluation", "PointSpec", "command", "evaluate", "report", "run", "spec", "write_scenes"]
