"""The report's Markdown: ``index.md``, ``claims.md`` and one page per figure, and the verdict
counts (:func:`summary_line`, :func:`undecided_line`) the command line prints too."""

from __future__ import annotations

import re
from typing import Any

from .figures import FIG_DIR, FigureSpec, Page
from .labels import bias_text, fmt, model_bias_text, num
from .points import Point, wall_cells


def cell(s: Any) -> str:
    """Text safe inside a Markdown table cell."""
    return str("" if s is None else s).replace("|", "\\|").replace("\n", " ").strip()


def table(head: list[str], body: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def cost_md(pts: dict, costs: dict | None) -> list[str]:
    """The campaign's cost: measured per published point, and the plan's estimate for a fresh clone."""
    out = ["", "## Cost", ""]
    body, cpu, wall = [], 0.0, 0.0
    for n, p in sorted(pts.items()):
        c = (getattr(p.pub, "record", None) or {}).get("cost") or {}
        cs, ws = num(c.get("cpu_s")), num(c.get("wall_s"))
        cpu += cs or 0.0
        wall += ws or 0.0
        body.append(
            [n, p.model_name, fmt(cs / 3600 if cs else None, digits=2), fmt(ws / 3600 if ws else None, digits=2)]
        )
    if body:
        out += [
            "Measured, per published point (one rank unless the record says otherwise; this 2-core machine):",
            "",
            table(
                ["point", "model", "CPU h", "wall h"],
                body + [["**total**", "", f"**{cpu / 3600:.2f}**", f"**{wall / 3600:.2f}**"]],
            ),
        ]
    if costs:
        rates = costs.get("rates") or {}
        rate_txt = ", ".join(f"{k} {v:.2g}" for k, v in sorted(rates.items()))
        out += [
            "",
            f"Estimate for the whole campaign from a fresh clone (nothing in the store), at the rates this "
            f"machine measured (median over the published points, particle-steps per CPU s: {rate_txt}), on "
            f"{costs['cores']} cores, points scheduled longest first; escalations (stage 2) not included:",
            "",
            table(
                ["models", "points reduced", "CPU h", "wall h"],
                [
                    [k, f"{v['reduced']}/{v['points']}", f"{v['cpu_h']:.1f}", f"{v['wall_h']:.1f}"]
                    for k, v in costs["plans"].items()
                ],
            ),
        ]
        if costs.get("as_written"):
            out += [
                "",
                "Run as written by default (no study of their kind, or no adequate reduced model): "
                + ", ".join(f"{n} ({h:.2f} CPU h)" for n, h in costs["as_written"])
                + ".",
            ]
        out += predicted_vs_timed(costs)
    return out


def predicted_vs_timed(costs: dict) -> list[str]:
    """The plan's prediction for an empty store beside the campaign timed end to end (or "not yet timed")."""
    plan = (costs.get("plans") or {}).get("default (adequate reduced models)")
    if not plan:
        return []
    timed = costs.get("timed") or {}
    auto = plan.get("wall_h_np_auto")
    two = ", ".join(plan.get("two_rank_points") or []) or "none"
    measured = (
        [
            "measured (empty store, end to end)",
            fmt(num(timed.get("cpu_h")), digits=2),
            fmt(num(timed.get("wall_h")), digits=2),
            str(timed.get("source", "")),
        ]
        if timed
        else ["measured (empty store, end to end)", "not yet timed", "not yet timed", ""]
    )
    return [
        "",
        f"The campaign from an empty store, predicted and timed ({costs['cores']} cores; the prediction "
        "excludes stage 2):",
        "",
        table(
            ["", "CPU h", "wall h", "how"],
            [
                [
                    "predicted (the plan)",
                    f"{plan['cpu_h']:.2f}",
                    f"{plan['wall_h']:.2f}",
                    "one rank a point, longest first"
                    + (
                        f"; --np auto on an idle machine {auto:.2f} h (two ranks: {two})"
                        if auto is not None and abs(auto - plan["wall_h"]) > 0.005
                        else ""
                    ),
                ],
                measured,
            ],
        ),
    ]


def models_present(pts: dict[str, Point], names) -> list[list[str]]:
    """Each present point's model and its measured bias: the record's own, else its adequacy evidence
    per quantity (what the index lists)."""
    rows = []
    for n in names:
        if n in pts:
            p = pts[n]
            rows.append([n, p.model_name, bias_text(p.model.get("bias")) or model_bias_text(p.model) or "–"])
    return rows


# ---- claims ----------------------------------------------------------------------------------------


def _figures_of(source: str) -> set[int]:
    """Figure numbers a claim's ``source`` names ("Fig. 3, §4", "Figs. 5 and 8", "Figs. 3–5")."""
    out: set[int] = set()
    for m in re.finditer(r"Figs?\.\s*((?:\d+\s*(?:,|and|&|–|-)?\s*)+)", source or ""):
        text = m[1]
        for a, b in re.findall(r"(\d+)\s*[–-]\s*(\d+)", text):
            out.update(range(int(a), int(b) + 1))
        out.update(int(x) for x in re.findall(r"\d+", text))
    return out


def claims_of(spec: FigureSpec, rows: list[dict]) -> list[dict]:
    return [
        r
        for r in rows
        if spec.number in _figures_of(str(r.get("source", "")))
        or str(r.get("id", "")).startswith(f"F{spec.number}.")
        or any(str(r.get("id", "")).startswith(p) for p in spec.claim_ids)
    ]


def _verdict_class(v: Any) -> str:
    v = str(v or "").strip().lower()
    return v if v in ("pass", "fail", "information") else "undecided"


def _counts(rows: list[dict]) -> dict[str, int]:
    c = {"pass": 0, "fail": 0, "undecided": 0, "information": 0}
    for r in rows:
        c[_verdict_class(r.get("verdict"))] += 1
    return c


def _physics(rows: list[dict]) -> list[dict]:
    """The rows counted as physics claims: neither input echoes nor information."""
    return [r for r in rows if r.get("kind") not in ("input", "information")]


def physics_counts(rows: list[dict]) -> dict[str, int]:
    """``{"pass", "fail", "undecided"}`` counts of the physics claims (the report's verdict classes)."""
    c = _counts(_physics(rows))
    return {k: c[k] for k in ("pass", "fail", "undecided")}


def summary_line(rows: list[dict]) -> str:
    """``"physics: N pass, M fail, K undecided; inputs: ..."``: physics claims and input echoes apart.

    A row whose ``kind`` is ``"input"`` is an input echo, ``"information"`` a claim reported for
    information (counted apart, after the physics, when there is one); every other row is physics.
    """
    inp = [r for r in rows if r.get("kind") == "input"]
    info = [r for r in rows if r.get("kind") == "information"]
    counted = lambda c: f"{c['pass']} pass, {c['fail']} fail, {c['undecided']} undecided"  # noqa: E731
    shown = f"; information (not counted): {len(info)}" if info else ""
    return f"physics: {counted(physics_counts(rows))}{shown}; inputs: {counted(_counts(inp))}"


def undecided_line(rows: list[dict]) -> str:
    """What the undecided verdicts are (not run, no value, within a reduced model's bias), by kind."""
    parts = []
    for kind, sel in (
        ("physics", _physics(rows)),
        ("inputs", [r for r in rows if r.get("kind") == "input"]),
    ):
        why: dict[str, int] = {}
        for r in sel:
            if _verdict_class(r.get("verdict")) == "undecided":
                v = str(r.get("verdict") or "no verdict")
                why[v] = why.get(v, 0) + 1
        parts.append(f"{kind} " + (", ".join(f"{n} {v}" for v, n in sorted(why.items())) or "none"))
    return "Undecided: " + "; ".join(parts) + "."


def _model_cell(r: dict) -> str:
    """The model(s) behind a claim and their measured bias.

    ``model`` is a name, or ``{point: name}`` for a claim on several points (then ``bias`` is
    ``{point: bias}``); points run as written without a bias collapse to "as written".
    """
    model, bias = r.get("model"), r.get("bias")
    if isinstance(model, dict):
        if not model:
            return "–"
        biases = bias if isinstance(bias, dict) and set(bias) <= set(model) else {}
        if set(model.values()) == {"as written"} and not any(bias_text(b) for b in biases.values()):
            return "as written"
        parts = []
        for point, name in model.items():
            b = bias_text(biases.get(point))
            parts.append(f"{point}: {name}" + (f" (bias {b})" if b else ""))
        return "; ".join(parts)
    b = bias_text(bias)
    model = model or "–"
    return f"{model}; bias {b}" if b else str(model)


_CLAIM_HEAD = [
    "claim",
    "source",
    "paper",
    "tolerance source",
    "ours ± error",
    "model (measured bias)",
    "procedure",
    "verdict",
    "note",
]


def _claim_row(r: dict) -> list[str]:
    verdict = str(r.get("verdict") or "undecided")
    mark = {"pass": "**pass**", "fail": "**FAIL**"}.get(verdict, verdict)
    note = "; ".join(x for x in (r.get("note"), r.get("bias_check")) if x)
    return [
        f"{r.get('id', '?')}: {r.get('text', '')}",
        r.get("source", ""),
        r.get("paper", ""),
        r.get("tolerance_source") or "–",
        r.get("ours", ""),
        _model_cell(r),
        r.get("procedure") or "–",
        mark,
        note,
    ]


def claims_md(rows: list[dict]) -> str:
    out = [
        "# Claims of Third et al. (2010) against our runs",
        "",
        "[index](index.md)",
        "",
        f"**{summary_line(rows)}**",
        "",
        "A value claim passes when |ours − paper| ≤ tol + 2σ; ranges, trends and comparisons use the rules "
        "of `liggghts_drum/check.py`. *Undecided* is every verdict that is neither pass nor fail (not run, "
        "no value). The model column names the model each value came from (“as written” or a reduced "
        "model) with the bias its adequacy study measured.",
        "",
    ]
    info = [r for r in rows if r.get("kind") == "information"]
    sections = [("Physics claims", _physics(rows), "physics")]
    if info:
        sections.append(("Information (reported with its rule's verdict, not counted)", info, "information"))
    sections.append(
        (
            "Input echoes (the scene or the analysis settings say what the paper says)",
            [r for r in rows if r.get("kind") == "input"],
            "inputs",
        )
    )
    for title, sel, label in sections:
        c = _counts(sel)
        count = (
            f"{label}: {len(sel)}"
            if label == "information"
            else f"{label}: {c['pass']} pass, {c['fail']} fail, {c['undecided']} undecided"
        )
        out += [f"## {title}", "", count, ""]
        out += [table(_CLAIM_HEAD, [_claim_row(r) for r in sel]) if sel else "(none)", ""]
    out += _failures_md(rows)
    return "\n".join(out)


def _failures_md(rows: list[dict]) -> list[str]:
    """Every failing claim with its measured explanation (``explanations.toml``), or flagged without one."""
    fails = [r for r in rows if r.get("verdict") == "fail"]
    if not fails:
        return []
    out = ["## Failures, explained", ""]
    for r in fails:
        ex = r.get("explanation") or {}
        if ex:
            ev = f" ({ex['evidence']})" if ex.get("evidence") else ""
            stale = ex.get("stale") or []
            flag = f" **Stale: the store no longer gives what this quotes: {'; '.join(stale)}.**" if stale else ""
            out.append(
                f"- **{r['id']}** ({cell(r.get('ours'))} against {cell(r.get('paper'))}): {ex['cause']}{ev}{flag}"
            )
        else:
            out.append(f"- **{r['id']}**: **not explained yet**")
    return out + [""]


def _tolerances_md(rows: list[dict]) -> list[str]:
    """Every claim's tolerance and where it comes from (values.toml ``tolerance_source``), by category."""
    if not rows:
        return []
    by: dict[str, int] = {}
    for r in rows:
        cat = str(r.get("tolerance_source") or "not given").partition(":")[0]
        by[cat] = by.get(cat, 0) + 1
    return [
        "",
        "## Tolerances and where they come from",
        "",
        "Each claim's tolerance is the precision the paper states (`paper`), a figure's reading resolution "
        "(`figure`), a physical argument (`physics`), a threshold that is the analysis's own or the project's "
        "reading of a word (`analysis`), or exact for an input (`input`): "
        + ", ".join(f"{k} {v}" for k, v in sorted(by.items()))
        + ".",
        "",
        table(
            ["claim", "kind", "paper (tolerance)", "tolerance source"],
            [
                [r.get("id", "?"), r.get("kind", ""), r.get("paper", ""), r.get("tolerance_source") or "not given"]
                for r in rows
            ],
        ),
    ]


# ---- pages -----------------------------------------------------------------------------------------


def fig_name(n: int) -> str:
    return f"fig{n:02d}"


def page_md(
    spec: FigureSpec,
    page: Page,
    missing: list[str],
    no_data: list[str],
    pts: dict[str, Point],
    claims: list[dict],
    failed: str | None,
) -> str:
    n = spec.number
    name = fig_name(n)
    nav = ["[index](index.md)", "[claims](claims.md)"]
    if n > 3:
        nav.append(f"[← Fig. {n - 1}]({fig_name(n - 1)}.md)")
    if n < 12:
        nav.append(f"[Fig. {n + 1} →]({fig_name(n + 1)}.md)")
    out = [f"# Fig. {n}: {spec.title}", "", " · ".join(nav), ""]
    if missing:
        out += [f"**not run: {', '.join(missing)}**", ""]
    if no_data:
        out += [f"**published without the data this figure needs: {', '.join(no_data)}**", ""]
    out += [f"**The paper.** {spec.paper}", "", f"**Here.** {page.here}", ""]
    if failed:
        out += [f"**The figure could not be drawn:** {failed}", ""]
    out += [f"![Fig. {n}]({FIG_DIR}/{name}.png)", "", f"([SVG]({FIG_DIR}/{name}.svg))", ""]
    for note in page.notes:
        out += [note, ""]
    models = models_present(pts, spec.points + spec.extra_points)
    out += ["## Models", ""]
    if models:
        out += [
            "Each curve's model: “as written” is the paper's scene; a reduced model is named in the legend.",
            "",
            table(["point", "model", "measured bias"], models),
            "",
        ]
    else:
        out += ["(no point of this figure is published)", ""]
    if page.table:
        out += ["## The paper's values and ours", "", table(page.table_head, page.table), ""]
    out += ["## Claims", ""]
    if claims:
        out += [f"{summary_line(claims)}", "", table(_CLAIM_HEAD, [_claim_row(r) for r in claims]), ""]
    else:
        out += ["(no claim names this figure)", ""]
    return "\n".join(out)


def index_md(
    rows: list[dict],
    pages: list[tuple[FigureSpec, list[str], list[dict]]],
    pts: dict[str, Point],
    costs: dict | None = None,
) -> str:
    out = [
        "# Third et al. (2010), Granular Matter 12:587–595: the campaign report",
        "",
        f"**{summary_line(rows)}**",
        "",
        undecided_line(rows),
        "",
        "Physics claims are what the paper found; input echoes are the values the paper's scene and analysis "
        "set, checked to be what we ran. Every page shows the paper's figure as we reproduce it, the values the "
        "paper states drawn on it, and the claims of that figure.",
        "",
        "## Contents",
        "",
        f"- [All claims](claims.md) ({len(rows)})",
    ]
    for spec, missing, claims in pages:
        c = _counts(claims)
        run = len(spec.points) - len(missing)
        out.append(
            f"- [Fig. {spec.number}: {spec.title}]({fig_name(spec.number)}.md): {run}/{len(spec.points)} "
            f"points run; claims {c['pass']} pass, {c['fail']} fail, {c['undecided']} undecided"
            + (f"; not run: {', '.join(missing)}" if missing else "")
        )
    fails = _failures_md(rows)
    if fails:
        out += ["", *fails[:-1]]
    out += _tolerances_md(rows)
    out += ["", "## Published points", ""]
    if pts:
        out.append(
            table(
                ["point", "model", "measured bias", "regime", "θ", "v_wall/ωR"],
                [
                    [
                        n,
                        p.model_name,
                        model_bias_text(p.model) or "–",
                        wall_cells(p)["regime"],
                        fmt(p.s("angle_of_repose_deg"), p.s("angle_of_repose_err_deg"), unit="°"),
                        wall_cells(p)["vr"],
                    ]
                    for n, p in sorted(pts.items())
                ],
            )
        )
    else:
        out.append("(the store is empty)")
    out += cost_md(pts, costs)
    return "\n".join(out) + "\n"
