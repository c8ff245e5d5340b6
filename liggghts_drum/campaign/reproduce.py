"""``python -m liggghts_drum reproduce [PAPER_DIR] -o OUT``: every simulation of a paper, every claim decided.

A paper folder (``reference/third2010``) holds ``paper.toml`` (its simulations as a sweep),
``values.toml`` (its claims) and ``results/`` (the results store: committed analyses of finished
points, :mod:`.store`). ``reproduce``

1. **plans** every point: the claims that use it set the accuracy it needs (:mod:`.adequacy`), and
   the cheapest studied reduced model adequate for all of them is chosen, else the scene as written
   (``--full``: always as written). A point published in the store with exactly that scene is done;
2. **runs** the rest as one resumable sweep in ``OUT`` (longest first, so the short points fill the
   cores at the end; ``--budget-cpu-h`` keeps the cheapest points that fit the predicted budget;
   ``--np auto`` gives a sphere point two ranks where a core would otherwise idle),
   **publishing** each point into the store the moment it finishes (nothing is lost with the
   machine once the store is committed);
3. **decides** every claim from the store (:func:`campaign_rows`: inputs and physics counted apart;
   a verdict closer to its threshold than the model's bias bound is *undecided*) and writes the
   report (``OUT/report``; ``--report-dir`` for the committed copy).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import data
from ..check import Claim, Result, catalogue, combined, is_input_claim, load_claims, match
from ..check import evaluate as evaluate_claim
from ..errors import InputError
from ..io import read_json, write_json
from ..runfolder import this_command
from ..selection import AS_WRITTEN, as_written, default_studies, model_name
from . import adequacy, pairs
from .planned import RATE, PlannedPoint, rates_of
from .results import as_results
from .store import (
    Finished,
    Published,
    Store,
    as_written_of,
    load_store,
    matches,
    publish,
    publishing,
    read_point,
    refresh_model,
)
from .timing import TimingLog, write_summary

log = logging.getLogger(__name__)

# the package's paper folder: reference/third2010 in a checkout (the data link resolved), the installed
# copy in a wheel, whose claims can be read but whose results store cannot be written (command() refuses)
DEFAULT_PAPER = data.paper_dir().resolve()
PLAN_FILE = "plan.json"
#: The campaign timed end to end from an empty store (``cpu_h``, ``wall_h``, ``cores``, ``source``:
#: the timing log it comes from), beside the plan's prediction in the report's cost section.
TIMING_FILE = "timing.json"
MODEL_FILE = "campaign_model.json"


def calibrated_rates(store: str | Path) -> dict[str, float]:
    """Particle-steps per CPU s by shape, measured by the store's records (:func:`.planned.rates_of`)."""
    return rates_of(load_store(store).values())


def _paper_files(paper_dir: Path) -> tuple[Path, Path]:
    paper, values = paper_dir / "paper.toml", paper_dir / "values.toml"
    for f in (paper, values):
        if not f.exists():
            raise InputError("PAPER_DIR", str(paper_dir), "a folder holding paper.toml and values.toml")
    return paper, values


class Campaign:
    """A paper folder and its results store, each read once: the plan, the verdicts and the report.

    ``paper.toml`` (the points), ``values.toml`` (the claims), ``explanations.toml`` and every
    entry of the store are read when the campaign is made; :meth:`plan`, :meth:`rows`,
    :meth:`rates` and :meth:`write_report` work from what was read. After a publish (a run, an
    adoption, a refreshed model record), :meth:`refresh` reads again only the entries it names.

    Parameters
    ----------
    paper_dir : path
        The paper folder (``paper.toml``, ``values.toml``, optional ``explanations.toml``).
    store : path, optional
        The results store (default ``paper_dir/results``).
    out : path, optional
        The campaign workspace (the sweep's; the plan does not depend on it).
    """

    def __init__(
        self, paper_dir: str | Path = DEFAULT_PAPER, store: str | Path | None = None, *, out: str | Path | None = None
    ):
        from ..sweep.spec import load_sweep

        self.paper_dir = Path(paper_dir)
        paper, values = _paper_files(self.paper_dir)
        self.store = Path(store) if store is not None else self.paper_dir / "results"
        self.points = load_sweep(paper, workspace=str(out) if out else None).points
        # the claims' catalogue: the reference scenes, then the paper's points (check.catalogue's,
        # from the points just read rather than paper.toml again)
        self.scenes = catalogue(None)
        self.scenes.update((p.scene.name, p.scene) for p in self.points)
        self.claims = load_claims(values, set(self.scenes))
        self.explained = explanations(self.paper_dir)
        self.stored = Store(self.store)  # every entry read once
        self._derived: dict[str, Any] = {}  # what is computed from the store as read (refresh clears it)

    # ---- the store as read -------------------------------------------------------------------------

    @property
    def published(self) -> dict[str, Published]:
        """The store's published points by name (:attr:`.store.Store.published` of what was read)."""
        return self.stored.published

    def entry(self, point: str) -> Published | None:
        """The store's entry ``store/point`` as read (None: none, or not a whole one)."""
        return self.stored.entry(point)

    def refresh(self, points: Sequence[str] | None = None) -> None:
        """Read again the store entries ``points`` (a publish changed them; None: the whole store)."""
        self.stored.refresh(points)
        self._derived.clear()

    def refresh_models(self, planned: Sequence[PlannedPoint]) -> list[str]:
        """Give every done point of ``planned`` the current evidence for its model
        (:func:`.store.refresh_model`, from its record as read); returns the points changed, read again."""
        changed = [
            pp.name
            for pp in planned
            if pp.done
            and self.entry(pp.name) is not None
            and refresh_model(self.store, pp.name, pp.model, self.entry(pp.name).record)
        ]
        if changed:
            self.refresh(changed)
        return changed

    def rates(self) -> dict[str, float]:
        """Particle-steps per CPU s by shape, measured by the store's records (:func:`.planned.rates_of`)."""
        if "rates" not in self._derived:
            self._derived["rates"] = rates_of(self.published.values())
        return self._derived["rates"]

    def results(self) -> list[Result]:
        """The store's points of the paper's scenes as results (:func:`.results.as_results`)."""
        if "results" not in self._derived:
            self._derived["results"] = as_results(self.published, self.scenes)
        return self._derived["results"]

    # ---- the plan ----------------------------------------------------------------------------------

    def plan(
        self,
        *,
        full: bool = False,
        fraction: float = adequacy.DEFAULT_FRACTION,
        studies: Sequence[dict] | None = None,
        rates: dict | None = None,
        escalate: bool = True,
        empty_store: bool = False,
        rule: str = "twins",
    ) -> list[PlannedPoint]:
        """Every point of the paper with the model it runs and whether the store already has it.

        Predicted costs use ``rates`` (default: :meth:`rates`). ``empty_store``: plan as a fresh
        clone would, with nothing published (:meth:`cost_estimate`).
        """
        shipped = studies is None
        studies = default_studies() if shipped else list(studies)
        evidence = self.pair_evidence(studies) if shipped else pairs.pair_evidence(self.claims, self.scenes, studies)
        store_there = not empty_store and self.store.exists()
        # second stage: a point whose reduced model left a claim within its bias bound runs as written
        escalated = {} if full or not escalate or not store_there else escalations(self.rows())
        rates = self.rates() if rates is None else rates
        seen, planned = set(), []
        for p in self.points:
            name = p.scene.name
            if name in seen:
                continue
            seen.add(name)
            needs = adequacy.needs_of(self.claims, name)
            if full:
                scene, model = p.scene, as_written("--full")
            else:
                scene, model = adequacy.choose(
                    p.scene, needs, studies, fraction=fraction, rule=rule, claim_evidence=evidence
                )
            if name in escalated and model_name(model) != AS_WRITTEN:
                scene, model = (
                    p.scene,
                    {
                        "name": AS_WRITTEN,
                        "escalated_from": model.get("name"),
                        "why": "escalated: " + ", ".join(escalated[name]) + " within the reduced model's bias bound",
                    },
                )
            pub = None if empty_store else self.entry(name)
            published = None if full else as_written_of(pub, p.scene)
            if published:
                scene, model = p.scene, published
            planned.append(PlannedPoint(name, p.scene, scene, model, matches(pub, scene), rates=rates))
        return planned

    def pair_evidence(self, shipped: Sequence[dict] | None = None) -> pairs.Evidence:
        """The ``profiles`` claims' own measured bias on the shipped studies (:mod:`.pairs`), once.

        ``shipped``: :func:`default_studies` when the caller has them loaded already.
        """
        if "pair_evidence" not in self._derived:
            studies = default_studies() if shipped is None else shipped
            self._derived["pair_evidence"] = pairs.pair_evidence(self.claims, self.scenes, studies)
        return self._derived["pair_evidence"]

    def cost_estimate(
        self,
        *,
        cores: int = 2,
        fraction: float = adequacy.DEFAULT_FRACTION,
        studies: Sequence[dict] | None = None,
        rule: str = "twins",
    ) -> dict:
        """The whole campaign's predicted cost from a fresh clone (empty store), default models and ``--full``.

        At the rates this store measured. Stage 2 (points escalated by their verdicts) cannot be
        predicted and is not included.
        """
        rates = self.rates()
        plans: dict[str, dict] = {}
        as_written_cost: list[tuple[str, float]] = []
        from ..engines import engine_for

        for label, full in (("default (adequate reduced models)", False), ("--full (every point as written)", True)):
            pts = self.plan(full=full, fraction=fraction, studies=studies, rates=rates, empty_store=True, rule=rule)
            cpu = [pp.predicted_cpu_s for pp in pts]
            ranks = assign_ranks(cpu, [engine_for(pp.scene).parallel(pp.scene) for pp in pts], cores)
            plans[label] = {
                "points": len(pts),
                "reduced": sum(not pp.as_written for pp in pts),
                "cpu_h": sum(cpu) / 3600.0,
                "wall_h": schedule_wall_s(cpu, cores) / 3600.0,
                # --np auto on an idle machine: two ranks where a core would otherwise idle
                "wall_h_np_auto": schedule_wall_s(cpu, cores, ranks) / 3600.0,
                "two_rank_points": [pp.name for pp, r in zip(pts, ranks, strict=True) if r > 1],
            }
            if not full:
                as_written_cost = [(pp.name, pp.predicted_cpu_s / 3600.0) for pp in pts if pp.as_written]
        return {
            "cores": cores,
            **({"rule": rule} if rule != "twins" else {}),
            "plans": plans,
            "as_written": as_written_cost,
            "rates": rates,
            "timed": read_json(self.paper_dir / TIMING_FILE),
        }

    # ---- the verdicts and the report ---------------------------------------------------------------

    def rows(self) -> list[dict]:
        """Every claim of the paper decided from the store (:func:`campaign_rows`), once per store state."""
        if "rows" not in self._derived:
            self._derived["rows"] = _rows(self)
        return self._derived["rows"]

    def stale_quotes(self) -> dict[str, list[str]]:
        """:func:`stale_quotes` of this paper folder and store."""
        return _stale_quotes(self)

    def write_report(
        self, out_dir: str | Path, costs: dict | None = None, rows: list[dict] | None = None
    ) -> tuple[list[dict], list[Path]]:
        """Claims table and figure pages into ``out_dir`` (``costs``: :meth:`cost_estimate`; ``rows``: :meth:`rows`)."""
        from .report import render_report

        rows = self.rows() if rows is None else rows
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_json(out_dir / "claims.json", {"summary": summary_line(rows), "rows": rows, "costs": costs})
        paths = render_report(self.report_points(), rows, out_dir, costs=costs)
        return rows, paths

    def report_points(self):
        """The published points as the report reads them, profiles and the paper's scenes with them
        (:func:`.report.points.read_points`), once per store state."""
        from .report.points import read_points

        if "points" not in self._derived:
            self._derived["points"] = read_points(self.published, self.scenes)
        return self._derived["points"]


def plan(
    paper_dir: str | Path = DEFAULT_PAPER,
    *,
    store: str | Path | None = None,
    full: bool = False,
    fraction: float = adequacy.DEFAULT_FRACTION,
    studies: Sequence[dict] | None = None,
    out: str | Path | None = None,
    rates: dict | None = None,
    escalate: bool = True,
    rule: str = "twins",
) -> list[PlannedPoint]:
    """:meth:`Campaign.plan` of the paper folder and store, read for this one plan."""
    return Campaign(paper_dir, store, out=out).plan(
        full=full, fraction=fraction, studies=studies, rates=rates, escalate=escalate, rule=rule
    )


def to_run(planned: Sequence[PlannedPoint], only: Sequence[str] = ()) -> list[PlannedPoint]:
    """The planned points a run would start: not done in the store, and among ``only`` when given."""
    return [pp for pp in planned if not pp.done and (not only or pp.name in only)]


def run(
    planned: Sequence[PlannedPoint],
    out: str | Path,
    *,
    store: str | Path,
    jobs: int | None = None,
    np: int | str | None = None,
    budget_cpu_h: float | None = None,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    poll_s: float = 30.0,
    only: Sequence[str] = (),
    cores: int | None = None,
) -> dict:
    """Run the points not yet in the store as one resumable sweep, publishing each as it finishes.

    The points are chosen cheapest first within ``budget_cpu_h`` (an interrupted or budgeted
    campaign keeps the most points), then queued **longest first** (:func:`schedule_order`), so
    the short points fill the cores at the end. ``np``: MPI ranks of every LIGGGHTS sphere point,
    or ``"auto"``: :func:`assign_ranks` on ``cores`` (default: this machine's), two ranks only where
    a core would otherwise idle, a point whose folder was started keeping the ranks it had (it
    resumes). ``only``: run just these points (by name; the rest of the plan waits).
    """
    from ..engines import engine_for
    from ..sweep import Sweep, Workspace, run_sweep
    from ..sweep.execute import cores_available
    from ..sweep.spec import Point

    out, store = Path(out), Path(store)
    todo = sorted(to_run(planned, only), key=lambda pp: pp.predicted_cpu_s)
    skipped = []
    if budget_cpu_h is not None:
        left, kept = budget_cpu_h * 3600.0, []
        for pp in todo:
            if pp.predicted_cpu_s <= left:
                kept.append(pp)
                left -= pp.predicted_cpu_s
            else:
                skipped.append(pp.name)
        todo = kept
    result: dict[str, Any] = {"ran": [pp.name for pp in todo], "over_budget": skipped, "published": []}
    if not todo:
        return result
    ws = Workspace(out)
    cpu = [pp.predicted_cpu_s for pp in todo]
    parallel = [engine_for(pp.scene).parallel(pp.scene) for pp in todo]
    if np == "auto":
        n_cores = cores or cores_available()
        busy = _outside_load(n_cores)
        if busy:  # measured: two ranks on a loaded machine run slower than one (RANK_EFFICIENCY)
            log.info("--np auto: one rank a point (%s)", busy)
        ranks = [1] * len(todo) if busy else assign_ranks(cpu, parallel, n_cores)
        for i, pp in enumerate(todo):  # a started folder resumes on the ranks it was started with
            for r in dict.fromkeys((ranks[i], pp.scene.engine.np, 1)):
                if parallel[i] and ws.point_dir(pp.scene.on_ranks(r).digest()).exists():
                    ranks[i] = r
                    break
    elif np is not None:
        ranks = [int(np) if par else pp.scene.engine.np for pp, par in zip(todo, parallel, strict=True)]
    else:
        ranks = [pp.scene.engine.np for pp in todo]
    todo = [dataclasses.replace(pp, scene=pp.scene.on_ranks(r)) for pp, r in zip(todo, ranks, strict=True)]
    todo = [todo[i] for i in schedule_order(cpu, ranks)]
    result["order"] = [pp.name for pp in todo]
    result["ranks"] = {pp.name: pp.scene.engine.np for pp in todo}
    result["digests"] = {pp.name: pp.scene.digest() for pp in todo}
    sweep = Sweep(
        name="reproduce",
        description="campaign points not yet in the results store",
        workspace=out,
        series=(),
        points=tuple(Point(pp.scene, ("reproduce",), {"name": pp.name, **_np_param(pp.scene)}) for pp in todo),
        source=str(out / PLAN_FILE),
    )
    ws.prepare(sweep)
    for pp in todo:
        write_json(ws.point_dir(pp.scene.digest()) / MODEL_FILE, {"point": pp.name, "model": pp.model})
    finished = [Finished(pp.name, ws.point_dir(pp.scene.digest()), pp.written, model=pp.model) for pp in todo]
    with publishing(lambda: finished, store, poll_s=poll_s) as published:
        res = run_sweep(
            sweep, jobs=jobs, timeout_s=timeout_s, retry_failed=retry_failed, progress=progress, cores=cores
        )
    result["published"] = sorted(published)
    result["counts"] = res.get("counts")
    return result


#: ``--np auto`` gives no point two ranks when the 1-minute load average is above this many cores'
#: worth before the campaign starts: under load the ranks wait on each other (:data:`RANK_EFFICIENCY`).
AUTO_NP_MAX_LOAD = 0.5


def _outside_load(cores: int) -> str:
    """Why the machine is too busy for two-rank points ("" when it is quiet enough)."""
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - not on this platform
        return ""
    return f"load average {load:.1f} on {cores} cores" if load > AUTO_NP_MAX_LOAD else ""


def _np_param(scene) -> dict:
    return {"engine.np": scene.engine.np} if scene.engine.np != 1 else {}


def adopt(
    run_dirs: Sequence[str | Path], planned: Sequence[PlannedPoint], store: str | Path, *, dry_run: bool = False
) -> list[str]:
    """Publish finished runs made elsewhere (e.g. a family study's reference) as the points they are.

    A run is a point's when its scene's digest is the point's scene as written (published as
    written) or the planned reduced model's; anything else is an input error naming the run.
    With ``dry_run`` every run is checked and named but nothing is published.
    """
    from ..runfolder import RunFolder

    names = []
    for d in map(Path, run_dirs):
        folder = RunFolder(d, key="--adopt")
        try:
            scene = folder.saved_scene() if folder.done() else None
        except InputError:
            scene = None
        if scene is None:
            raise InputError("--adopt", str(d), "a finished, analysed run folder (run.json ok, scene.toml, analysis/)")
        digest = scene.digest()
        pp = next((pp for pp in planned if digest in (pp.written.digest(), pp.scene.digest())), None)
        if pp is None:
            raise InputError("--adopt", str(d), f"a run of one of the paper's points (scene {digest} is none of them)")
        model = as_written(f"adopted: {d.name}") if digest == pp.written.digest() else pp.model
        if not dry_run:
            publish(d, store, pp.name, paper_scene=pp.written, model=model)
        log.info("%s %s as %s (%s)", "would adopt" if dry_run else "adopted", d, pp.name, model.get("name"))
        names.append(pp.name)
    return names


# ---- verdicts -------------------------------------------------------------------------------------


def _margin(c: Claim, values: dict[str, tuple]) -> float:
    """Distance of the result from the claim's threshold, in the quantity's units (+ pass, − fail)."""
    vs = [(v, e) for v, e, _n in values.values()]
    k = c.sigmas
    if c.kind == "value":
        return min(c.tol + 2 * e - abs(v - c.paper) for v, e in vs)
    if c.kind == "min":
        return min(v - k * e - c.paper for v, e in vs)
    if c.kind == "max":
        return min(c.paper - (v + k * e) for v, e in vs)
    if c.kind == "between":
        return min(min(v - c.lo, c.hi - v) for v, e in vs)
    if c.kind == "spread":
        spread = max(v for v, _ in vs) - min(v for v, _ in vs)
        return spread - c.paper if c.relation == ">=" else c.paper - spread
    if c.kind == "compare":
        (a, ea, _), (b, eb, _) = values[c.scenes[0]], values[c.scenes[1]]
        sig = math.hypot(ea, eb)
        return {">": a - b - k * sig, "<": b - a - k * sig, "~": c.tol + 2 * sig - abs(a - b)}[c.relation]
    return math.nan  # trend: decided step by step below


def _profiles_margin(c: Claim, matched: dict) -> float:
    """A ``profiles`` claim's distance from its threshold: the threshold less the worst pair (+ pass)."""
    from ..check import profile_pairs

    pairs = profile_pairs(c, matched)
    return min(c.paper - (v + c.sigmas * e) for v, e in pairs.values()) if pairs else math.nan


def _bound(result, claim: Claim) -> float:
    """The model's bias bound for this claim (0 for a point run as written; inf without evidence
    for the claim's quantity as it reads now)."""
    model = result.model or {}
    if model_name(model) == AS_WRITTEN:
        return 0.0
    a = (model.get("adequacy") or {}).get(claim.id) or {}
    b = a.get("bound")
    if a.get("quantity") not in (None, adequacy.evidence_quantity(claim.quantity)):
        return math.inf  # the evidence is for what the claim read before
    return float(b) if isinstance(b, (int, float)) else math.inf


def _bias_only(result, claim: Claim) -> bool:
    """The point's model bounds this claim by its bias alone (``--adequacy-rule pooled``), its noise
    left to the verdict."""
    a = ((result.model or {}).get("adequacy") or {}).get(claim.id) or {}
    return model_name(result.model) != AS_WRITTEN and a.get("rule") == "pooled"


def campaign_rows(store: str | Path, paper_dir: str | Path = DEFAULT_PAPER) -> list[dict]:
    """Every claim of the paper decided from the results store, with the model behind it."""
    return Campaign(paper_dir, store).rows()


def _rows(campaign: Campaign) -> list[dict]:
    matched = match(campaign.results(), campaign.scenes)
    explained = campaign.explained
    stale = campaign.stale_quotes() if explained else {}
    rows = []
    for c in campaign.claims:
        row = evaluate_claim(c, matched)
        kind = "input" if is_input_claim(c) else "information" if c.information else "physics"
        models = {s: model_name(matched[s][0].model) for s in c.scenes if matched.get(s)}
        bounds = {s: _bound(matched[s][0], c) for s in c.scenes if matched.get(s)}
        verdict, note, escalate, bias_check = row.verdict, row.note, [], ""
        if kind == "physics" and verdict in ("pass", "fail"):
            vals = {s: combined(matched[s], c.quantity) for s in c.scenes}
            short: list[tuple[str, str]] = []
            if c.kind == "trend":
                order = sorted(
                    c.scenes,
                    key=lambda s: (
                        (matched[s][0].paper_scene or matched[s][0].scene)
                        .to_dict()
                        .get(c.x.split(".")[0], {})
                        .get(c.x.split(".")[1], 0)
                    ),
                )
                # each step must exceed what the two models' biases could do to it (no cancellation assumed)
                short = [
                    (a, b)
                    for a, b in zip(order, order[1:])
                    if bounds.get(a, 0.0) + bounds.get(b, 0.0) > 0
                    and abs(vals[b][0] - vals[a][0]) <= bounds.get(a, 0.0) + bounds.get(b, 0.0)
                ]
                undecided = bool(short)
                bias_check = _step_check(order, vals, bounds)
            elif c.kind == "equals":
                undecided = False
            else:
                m = _margin(c, vals) if c.kind != "profiles" else _profiles_margin(c, matched)
                summed = c.kind in ("compare", "spread", "profiles")  # a difference: both sides' biases add
                total = sum(bounds.values()) if summed else max(bounds.values(), default=0.0)
                undecided = total > 0 and not adequacy.decided(m, total)
                if total > 0:
                    bias_check = f"margin {m:.3g} against the models' bias bound {total:.3g}"
                biased_only = [s for s in bounds if _bias_only(matched[s][0], c)]
                if not undecided and m < 0 and c.kind in ("min", "max") and biased_only:
                    # a bias-only bound: a fail must be clear of the run's own errors too (adequacy.clear_fail_margin)
                    sure = adequacy.clear_fail_margin(c.kind, c.paper, c.sigmas, [vals[s][:2] for s in c.scenes])
                    undecided = not sure > total
                    bias_check += f"; the fail clear of {c.sigmas:g} errors by {sure:.3g} (pooled bias bound)"
            if undecided:
                note = (note + "; " if note else "") + "margin within the reduced model's bias bound: run as written"
                verdict = "undecided"
                involved = {s for pair in short for s in pair} if c.kind == "trend" else set(bounds)
                escalate = sorted(s for s, b in bounds.items() if b > 0 and s in involved)
        if kind == "physics":
            short_runs = _not_decorrelated(c, matched)
            if short_runs:  # said, not decided on: the verdict stands on the claim's own margins
                note = (note + "; " if note else "") + (
                    f"error bars of {', '.join(short_runs)} are lower bounds (its steady frames hold fewer "
                    "decorrelated blocks than the analysis asks: run longer)"
                )
        bias = {
            s: (matched[s][0].model or {}).get("adequacy", {}).get(c.id, {}).get("bias")
            for s in c.scenes
            if matched.get(s)
        }
        rows.append(
            {
                "id": c.id,
                "text": c.text,
                "source": c.source,
                "kind": kind,
                "paper": row.paper,
                "ours": row.ours,
                "verdict": verdict,
                "model": models,
                "bias": bias,
                "bound": bounds,
                "procedure": _procedure(c),
                "tolerance_source": c.tolerance_source,
                "bias_check": bias_check,
                "note": note,
                "escalate": escalate,
                "explanation": ({**explained[c.id], "stale": stale.get(c.id, [])} if c.id in explained else None),
            }
        )
    return rows


def _not_decorrelated(c: Claim, matched: dict) -> list[str]:
    """The claim's points whose analysis says its steady frames are too few decorrelated blocks."""
    return [s for s in c.scenes if matched.get(s) and (matched[s][0].summary or {}).get("steady_decorrelated") is False]


def _step_check(order: Sequence[str], vals: dict[str, tuple], bounds: dict[str, float]) -> str:
    """An ordering's closest step against what its two points' model biases could do to it ("" when
    every point ran as written): the trend's bias check, as a scalar claim's margin is checked."""
    steps = [
        (abs(vals[b][0] - vals[a][0]), bounds.get(a, 0.0) + bounds.get(b, 0.0), a, b) for a, b in zip(order, order[1:])
    ]
    biased = [t for t in steps if t[1] > 0]
    if not biased:
        return ""
    d, bound, a, b = min(biased, key=lambda t: t[0] - t[1])
    return f"closest step {d:.3g} ({a} to {b}) against the models' bias bound {bound:.3g}"


EXPLANATIONS_FILE = "explanations.toml"


def explanations(paper_dir: str | Path = DEFAULT_PAPER) -> dict[str, dict]:
    """``claim id -> {"cause": ..., "evidence": ...}`` from the paper folder's ``explanations.toml``.

    Why a claim fails (or is decided by a procedure other than the obvious one), as measured —
    the report prints it beside every failing claim and flags a failure without one.
    """
    import tomllib

    f = Path(paper_dir) / EXPLANATIONS_FILE
    if not f.exists():
        return {}
    try:
        data = tomllib.loads(f.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(
            EXPLANATIONS_FILE, str(f), f"a TOML file of [claim-id] tables with cause and evidence ({exc})"
        ) from None
    bad = [k for k, v in data.items() if not (isinstance(v, dict) and isinstance(v.get("cause"), str))]
    if bad:
        raise InputError(EXPLANATIONS_FILE, bad[0], "a [claim-id] table with a cause string (and an evidence path)")
    for k, v in data.items():
        for i, q in enumerate(v.get("quotes") or []):
            ok = (
                isinstance(q, dict)
                and isinstance(q.get("point"), str)
                and isinstance(q.get("text"), str)
                and (isinstance(q.get("quantity"), str) or isinstance(q.get("bound"), str))
                and q.get("of", "value") in ("value", "error")
            )
            if not ok:
                raise InputError(
                    f"{EXPLANATIONS_FILE}: {k}.quotes[{i}]",
                    q,
                    "a table with point, text and quantity (or bound = claim id); optional of = value|error, "
                    "scale, store (a store folder relative to the repository)",
                )
    return data


def quoted_value(quote: dict, results: dict, root: Path) -> float | None:
    """The number a quote of an explanation names, as it reads now: a quantity of a published point
    (:func:`liggghts_drum.check.quantity`, its value or error, times ``scale``), or the bias bound the
    point's model evidence gives a claim (``bound = <claim id>``). None when the point is not there.

    ``quote["store"]`` (a store-layout folder relative to the repository, e.g. a family study's
    ``points/``) reads the point there instead of the campaign's store.
    """
    from ..check import quantity

    if quote.get("store"):
        pub = read_point(root / quote["store"] / quote["point"])
        r = (
            None
            if pub is None
            else Result(pub.path, pub.scene, {"status": "ok"}, pub.summary, pub.profile, model=pub.model)
        )
    else:
        r = results.get(quote["point"])
    if r is None:
        return None
    if quote.get("bound"):
        b = ((r.model or {}).get("adequacy") or {}).get(quote["bound"], {}).get("bound")
        return float(b) if isinstance(b, (int, float)) else None
    v, e = quantity(r, quote["quantity"])
    v = e if quote.get("of") == "error" else v
    return float(v) * float(quote.get("scale", 1.0)) if isinstance(v, (int, float)) else None


def stale_quotes(store: str | Path, paper_dir: str | Path = DEFAULT_PAPER) -> dict[str, list[str]]:
    """``claim id -> problems`` for every explanation whose quoted numbers the store no longer gives.

    A quote is stale when its ``text`` is not in the explanation's cause, or when the value it names,
    rounded to the decimals of its text, is another number (or missing). An explanation without
    quotes names none of its store values and is listed too. Empty when every explanation is current.
    """
    return Campaign(paper_dir, store).stale_quotes()


def _stale_quotes(campaign: Campaign) -> dict[str, list[str]]:
    results = {r.point: r for r in campaign.results()}
    root = campaign.paper_dir.resolve().parents[1]
    out: dict[str, list[str]] = {}
    for cid, ex in campaign.explained.items():
        problems = [] if ex.get("quotes") else ["quotes no store value (add quotes = [...])"]
        for q in ex.get("quotes") or []:
            what = f"{q['point']} {q.get('quantity') or 'bound ' + q['bound']}" + (
                " error" if q.get("of") == "error" else ""
            )
            if q["text"] not in ex["cause"]:
                problems.append(f"'{q['text']}' ({what}) is not in the cause")
                continue
            v = quoted_value(q, results, root)
            dec = len(q["text"].partition(".")[2])
            now = None if v is None else f"{v:.{dec}f}"
            if now != q["text"].replace("−", "-"):
                problems.append(f"'{q['text']}' ({what}) reads {now if now is not None else 'nothing'} now")
        if problems:
            out[cid] = problems
    return out


def escalations(rows: Sequence[dict]) -> dict[str, list[str]]:
    """Points whose reduced model left a claim undecided, each with the claims it must decide as written."""
    out: dict[str, list[str]] = {}
    for r in rows:
        for s in r.get("escalate") or ():
            out.setdefault(s, []).append(r["id"])
    return out


def _procedure(c: Claim) -> str:
    q = c.quantity
    if q.startswith("summary.nakagawa.paper_procedure"):
        return "paper's Fig. 4 fit: r0 = 29 mm set, Omega_hat = 10 rpm, least squares over 7.5 mm <= r <= r0"
    if q.startswith("summary.nakagawa"):
        return "eq. (1) fit with r0 optimised (information)"
    if q == "summary.angle_of_repose_deg":
        return "free-surface line fit over the central 60 % of the chord, per frame, steady mean"
    if q in ("profile.wall_layer_slip", "profile.wall_layer_velocity_ratio"):
        return (
            "TVP along A-B read in the outermost particle layer (r >= R - d_p), "
            "against rigid rotation (the TVP figures)"
        )
    if q == "profile.wall_layer_spin_over_omega":
        return "spin profile along A-B read in the outermost particle layer (Fig. 8)"
    if q.startswith("summary.wall"):
        return "particles touching the wall (rho + a >= R - 0.1 a) in the central band, steady mean"
    if is_input_claim(c):
        return "input of the paper's scene"
    return c.kind + " rule of liggghts_drum/check.py"


def summary_line(rows: list[dict]) -> str:
    """Physics claims and input echoes counted apart (the report's rule: :func:`.report.summary_line`)."""
    from .report.pages import summary_line as line
    from .report.pages import undecided_line

    n = {k: sum(r["kind"] == k for r in rows) for k in ("physics", "information", "input")}
    info = f", {n['information']} information" if n["information"] else ""
    return f"{line(rows)} ({n['physics']} physics claims{info}, {n['input']} input echoes). {undecided_line(rows)}"


def format_plan(planned: Sequence[PlannedPoint], cores: int = 2) -> str:
    lines = [f"{'point':<20} {'status':<9} {'model':<26} {'CPU h':>7} {'as written':>10}  why"]
    for pp in planned:
        n_claims = len(pp.model.get("adequacy", {}))
        why = pp.model.get("why", "") if pp.as_written else f"adequate for {n_claims} claims ({pp.study})"
        lines.append(
            f"{pp.name:<20} {'done' if pp.done else 'to run':<9} {pp.model.get('name', '?'):<26} "
            f"{pp.predicted_cpu_s / 3600:7.2f} {pp.full_cpu_s / 3600:10.2f}  {why}"
        )
    todo = [pp for pp in planned if not pp.done]
    cpu = [pp.predicted_cpu_s for pp in todo]
    lines.append(
        f"{len(planned)} points, {len(planned) - len(todo)} in the store; to run: {len(todo)}, "
        f"~{sum(cpu) / 3600:.1f} CPU h, predicted wall ~{schedule_wall_s(cpu, cores) / 3600:.1f} h on {cores} "
        f"cores, longest first (as written: ~{sum(pp.full_cpu_s for pp in todo) / 3600:.1f} CPU h; "
        "escalations after the run not included)"
    )
    return "\n".join(lines)


#: Per-rank rate on ``n`` MPI ranks relative to one rank, measured on an idle machine: the base bed
#: (19,380 spheres) on two ranks ran at 0.96 of one rank's rate per rank
#: (``benchmarks/results/bench_liggghts.json``). Under outside load two ranks lose: 0.21 of one rank's
#: rate per rank on the f26 bed (11,220 spheres), 0.08 on its 10 d_p slice, at load 6-7 on this 2-core
#: machine (``benchmarks/results/bench_np.json``),
#: which is why ``--np auto`` gives a point two ranks only where a core would otherwise idle.
RANK_EFFICIENCY = {1: 1.0, 2: 0.96}


def rank_efficiency(np: int) -> float:
    """:data:`RANK_EFFICIENCY` of ``np`` ranks (unmeasured counts: the two-rank figure, an upper bound)."""
    return RANK_EFFICIENCY.get(int(np), RANK_EFFICIENCY[2])


def point_wall_s(cpu_s: float, np: int = 1) -> float:
    """Predicted wall of a point of one-rank CPU time ``cpu_s`` on ``np`` ranks."""
    return cpu_s / (np * rank_efficiency(np))


def schedule_order(cpu_s: Sequence[float], ranks: Sequence[int] | None = None) -> list[int]:
    """Indices of the points longest first (predicted wall on their ranks; ties: the given order).

    The order ``reproduce`` queues its points in: the longest point starts first, so the short ones
    fill the cores at the end instead of one long point running alone after them (LPT).
    """
    ranks = list(ranks) if ranks is not None else [1] * len(cpu_s)
    return sorted(range(len(cpu_s)), key=lambda i: (-point_wall_s(cpu_s[i], ranks[i]), i))


def schedule_wall_s(cpu_s: Sequence[float], cores: int, ranks: Sequence[int] | None = None) -> float:
    """Predicted wall of the points on ``cores`` cores as the local pool runs them.

    ``cpu_s``: one-rank CPU s per point; ``ranks``: the ranks each takes (default 1). The points
    start longest first (:func:`schedule_order`), each as soon as its ranks are free and none
    before it waits (the pool's rule, :func:`liggghts_drum.sweep.execute.run_pool`); with one rank
    each this is LPT list scheduling.
    """
    cores = max(1, int(cores))
    ranks = [min(int(r), cores) for r in ranks] if ranks is not None else [1] * len(cpu_s)
    running: list[tuple[float, int]] = []  # (end, ranks)
    t, free, end = 0.0, cores, 0.0
    for i in schedule_order(cpu_s, ranks):
        while free < ranks[i]:
            running.sort()
            t, r = running.pop(0)
            free += r
        running.append((t + point_wall_s(cpu_s[i], ranks[i]), ranks[i]))
        free -= ranks[i]
        end = max(end, running[-1][0])
    return end


def assign_ranks(cpu_s: Sequence[float], parallel: Sequence[bool], cores: int) -> list[int]:
    """Ranks per point for ``--np auto``: all on one rank, then each point that can use ``cores``
    ranks (longest first) is given them when that shortens the predicted wall (:func:`schedule_wall_s`).

    Two ranks cost CPU (:data:`RANK_EFFICIENCY`), so they pay only where a core would otherwise
    idle: a long point left alone at the end, not a queue that keeps both cores busy.
    """
    ranks = [1] * len(cpu_s)
    if cores < 2:
        return ranks
    best = schedule_wall_s(cpu_s, cores, ranks)
    for i in sorted((i for i, p in enumerate(parallel) if p), key=lambda i: -cpu_s[i]):
        trial = ranks.copy()
        trial[i] = cores
        w = schedule_wall_s(cpu_s, cores, trial)
        if w < best * (1 - 1e-9):
            ranks, best = trial, w
    return ranks


def cost_estimate(
    paper_dir: str | Path = DEFAULT_PAPER,
    *,
    cores: int = 2,
    fraction: float = adequacy.DEFAULT_FRACTION,
    studies: Sequence[dict] | None = None,
    store: str | Path | None = None,
) -> dict:
    """:meth:`Campaign.cost_estimate` of the paper folder (rates from ``store``, default its ``results``)."""
    return Campaign(paper_dir, store).cost_estimate(cores=cores, fraction=fraction, studies=studies)


def write_report(
    store: str | Path,
    out_dir: str | Path,
    paper_dir: str | Path = DEFAULT_PAPER,
    costs: dict | None = None,
    rows: list[dict] | None = None,
) -> tuple[list[dict], list[Path]]:
    """:meth:`Campaign.write_report` of the paper folder and store."""
    return Campaign(paper_dir, store).write_report(out_dir, costs, rows)


def command(
    paper_dir: str | None = None,
    *,
    output: str = "runs/third2010",
    store: str | None = None,
    full: bool = False,
    fraction: float = adequacy.DEFAULT_FRACTION,
    jobs: int | None = None,
    np: int | None = None,
    budget_cpu_h: float | None = None,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    dry_run: bool = False,
    report_only: bool = False,
    report_dir: str | None = None,
    quiet: bool = False,
    launcher: str = "local",
    slurm: dict | None = None,
    adopt_runs: Sequence[str] = (),
    only: Sequence[str] = (),
    rule: str = "twins",
) -> int:
    """What ``python -m liggghts_drum reproduce`` does; returns the exit status.

    ``rule``: ``--adequacy-rule`` (:data:`liggghts_drum.selection.RULES`); with ``pooled`` the plan
    of the default rule is printed beside it.

    ``slurm``: with ``launcher="slurm"``, keywords of :func:`liggghts_drum.sweep.slurm.write_slurm`
    (``time_limit``, ``partition``, ``account``, ``extra``, ``mpi``, ``setup``, ``requeue``,
    ``requeue_lead_s``), checked there.
    """
    pdir = Path(paper_dir) if paper_dir else DEFAULT_PAPER
    if not paper_dir and not store and not data.in_checkout():
        # an installed package: its paper folder is read-only package data, not a results store
        raise InputError(
            "PAPER_DIR", str(pdir), "a clone's paper folder (reference/third2010), or --store DIR for the results"
        )
    store_dir = Path(store) if store else pdir / "results"
    if budget_cpu_h is not None and not (budget_cpu_h > 0):
        raise InputError("--budget-cpu-h", budget_cpu_h, "a positive number of CPU hours")
    if launcher == "slurm" and not (dry_run or report_only):  # before the store and the plan are written
        from ..sweep.slurm import check_options

        check_options(name="reproduce", jobs=jobs, timeout_s=timeout_s, **(slurm or {}))
    campaign = Campaign(pdir, store_dir, out=output)
    if not dry_run:
        # the evidence first (a stale bound would escalate a point its current evidence decides), then the plan
        refreshed = campaign.refresh_models(campaign.plan(full=full, fraction=fraction, escalate=False, rule=rule))
        if refreshed:
            log.info("model evidence refreshed in %s: %s (commit them)", store_dir, ", ".join(refreshed))
    planned = campaign.plan(full=full, fraction=fraction, rule=rule)
    unknown = sorted(set(only) - {pp.name for pp in planned})
    if unknown:
        raise InputError("--point", unknown[0], "a point of the paper: " + ", ".join(pp.name for pp in planned))
    if adopt_runs:
        adopted = adopt(adopt_runs, planned, store_dir, dry_run=dry_run)
        names = ", ".join(adopted)
        if dry_run:  # checked, named, nothing published: a dry run changes no store
            log.info("would adopt into %s: %s (--dry-run: nothing published)", store_dir, names)
        else:
            log.info("adopted into %s: %s (commit them)", store_dir, names)
            campaign.refresh(adopted)
            planned = campaign.plan(full=full, fraction=fraction, rule=rule)
    print(format_plan(planned))
    if rule != "twins" and not full:
        todo = [pp.predicted_cpu_s for pp in campaign.plan(fraction=fraction) if not pp.done]
        print(
            f"the default rule (--adequacy-rule twins) plans ~{sum(todo) / 3600:.1f} CPU h, "
            f"~{schedule_wall_s(todo, 2) / 3600:.1f} h wall on 2 cores"
        )
    write_json(
        Path(output) / PLAN_FILE,
        {
            "points": [
                {
                    "name": pp.name,
                    "digest": pp.scene.digest(),
                    "paper_digest": pp.written.digest(),
                    "done": pp.done,
                    "model": pp.model,
                    "predicted_cpu_s": pp.predicted_cpu_s,
                }
                for pp in planned
            ]
        },
    )
    if dry_run:
        return 0
    if not report_only and launcher == "slurm":
        return _slurm(planned, output, jobs=jobs, timeout_s=timeout_s, **(slurm or {}))
    todo = to_run(planned, only)
    # a call that runs points is a session of the campaign's timing log (campaign/timing.py)
    timed = TimingLog(output) if todo and not report_only else None
    with contextlib.ExitStack() as stack:
        if timed:  # its summary is rewritten however the session ends
            stack.callback(write_summary, output)
        end = stack.enter_context(timed.session(**_session_start(planned, todo, only))) if timed else {}
        status = _run_and_report(
            campaign,
            planned,
            output,
            store_dir,
            timed,
            report_only=report_only,
            report_dir=report_dir,
            full=full,
            fraction=fraction,
            rule=rule,
            jobs=jobs,
            np=np,
            budget_cpu_h=budget_cpu_h,
            timeout_s=timeout_s,
            retry_failed=retry_failed,
            quiet=quiet,
            only=only,
            end=end,
        )
    return status


def _session_start(planned: Sequence[PlannedPoint], todo: Sequence[PlannedPoint], only: Sequence[str]) -> dict:
    """The timing log's ``start`` fields: what the store had, what this call plans and its prediction."""
    from ..sweep.execute import cores_available

    cores = cores_available()
    cpu = [pp.predicted_cpu_s for pp in todo]
    return {
        "cores": cores,
        "planned": len(planned),
        "store_done": sum(pp.done for pp in planned),
        "only": list(only),
        "predicted": {"cpu_h": sum(cpu) / 3600.0, "wall_h": schedule_wall_s(cpu, cores) / 3600.0},
        "command": this_command(),
    }


def _run_and_report(
    campaign,
    planned,
    output,
    store_dir,
    timed,
    *,
    report_only,
    report_dir,
    full,
    fraction,
    rule,
    jobs,
    np,
    budget_cpu_h,
    timeout_s,
    retry_failed,
    quiet,
    only,
    end,
) -> int:
    """:func:`command`'s run (two stages) and report; fills ``end`` (the timing log's end line)."""
    status = 0
    if not report_only:
        budget = budget_cpu_h
        for stage in (1, 2):  # stage 2: points escalated to the scene as written by stage 1's verdicts
            res = run(
                planned,
                output,
                store=store_dir,
                jobs=jobs,
                np=np,
                budget_cpu_h=budget,
                timeout_s=timeout_s,
                retry_failed=retry_failed,
                progress=not quiet,
                only=only,
            )
            if timed and res.get("digests"):
                timed.append(
                    "points",
                    stage=stage,
                    points=[{"name": n, "digest": d, "np": res["ranks"][n]} for n, d in res["digests"].items()],
                    published=res["published"],
                    counts=res.get("counts"),
                )
            if res["published"]:
                campaign.refresh(res["published"])  # only the entries this stage published
                log.info(
                    "published to %s: %s (commit them: they outlive this machine)",
                    store_dir,
                    ", ".join(res["published"]),
                )
            if res["over_budget"]:
                log.warning("not started (over --budget-cpu-h): %s", ", ".join(res["over_budget"]))
            counts = res.get("counts") or {}
            if counts.get("failed") or counts.get("interrupted") or res["over_budget"]:
                status = 1 if counts.get("failed") else 3
                break
            if budget is not None:
                budget -= sum(pp.predicted_cpu_s for pp in planned if pp.name in res["ran"]) / 3600.0
            planned = campaign.plan(full=full, fraction=fraction, rule=rule)
            more = to_run(planned, only)
            if stage == 2 or not more or (budget is not None and budget <= 0):
                break
            log.info("escalated to the scene as written: %s", ", ".join(pp.name for pp in more))
    costs = campaign.cost_estimate(fraction=fraction, rule=rule)
    rows, _paths = campaign.write_report(Path(output) / "report", costs)
    if report_dir:
        campaign.write_report(report_dir, costs, rows)
    print(summary_line(rows))
    print(
        f"report: {Path(output) / 'report' / 'index.md'}"
        + (f" and {Path(report_dir) / 'index.md'}" if report_dir else "")
    )
    from .report.pages import physics_counts

    end.update(status=status, summary=summary_line(rows), verdicts=physics_counts(rows))
    return status


def _slurm(planned, output, *, jobs, timeout_s, **options) -> int:
    """Write the job array of the points not in the store.

    ``options``: :func:`~liggghts_drum.sweep.slurm.write_slurm`'s (``--slurm-time``, ``--mpi``,
    ``--slurm-setup``, ``--requeue``, ...), which checks them.
    """
    from ..sweep import Sweep, Workspace
    from ..sweep.slurm import write_slurm
    from ..sweep.spec import Point

    todo = [pp for pp in planned if not pp.done]
    sweep = Sweep(
        name="reproduce",
        description="campaign",
        workspace=Path(output),
        series=(),
        points=tuple(Point(pp.scene, ("reproduce",), {"name": pp.name}) for pp in todo),
        source=str(Path(output) / PLAN_FILE),
    )
    ws = Workspace(output)

    def prepare():
        ws.prepare(sweep)
        for pp in todo:
            write_json(ws.point_dir(pp.scene.digest()) / MODEL_FILE, {"point": pp.name, "model": pp.model})

    paths = write_slurm(
        ws,
        [pp.scene.digest() for pp in todo],
        name="reproduce",
        jobs=jobs,
        timeout_s=timeout_s,
        prepare=prepare,  # once the options are checked: a refusal writes no point folder
        **options,
    )
    log.info(
        "wrote %s; submit with: bash %s; then run reproduce again (locally) "
        "to publish the finished points and write the report",
        paths["array"],
        paths["submit"],
    )
    return 0


__all__ = [
    "Campaign",
    "PlannedPoint",
    "RATE",
    "calibrated_rates",
    "adopt",
    "campaign_rows",
    "command",
    "cost_estimate",
    "escalations",
    "explanations",
    "assign_ranks",
    "point_wall_s",
    "schedule_order",
    "schedule_wall_s",
    "stale_quotes",
    "quoted_value",
    "format_plan",
    "plan",
    "run",
    "summary_line",
    "write_report",
]
