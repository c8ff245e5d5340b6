"""The campaign report: one Markdown page per figure of Third et al. (2010), Figs. 3-12, and the claims.

:func:`render_report` reads published points (:mod:`liggghts_drum.campaign.store`) and the claim rows
the caller built from :mod:`liggghts_drum.check`, and writes::

    out_dir/
      index.md        the verdict counts (physics claims and input echoes apart) and the contents
      claims.md       every claim: source, paper, ours ± error, model used and its bias, procedure, verdict
      fig03.md ...    one page per paper figure: what the paper shows, what we show, the models,
      fig12.md        the paper's stated values beside ours, and the claims of that figure
      figures/figNN.png, figures/figNN.svg

The jobs apart: :mod:`.figures` draws (one spec per figure, shared recipes), :mod:`.pages` writes
the Markdown, :mod:`.labels` says how values and models read, :mod:`.points` reads the published
points. A point missing from the store is written as "not run" on the page and on the plot; the
report never fails for missing data. Plotting only reads the store.
"""

from __future__ import annotations

import logging
import textwrap
from pathlib import Path

from ... import figstyle as fs
from ...io import atomic_write_text
from .figures import FIG_DIR, FIGURES, Page, new_fig
from .pages import claims_md, claims_of, fig_name, index_md, page_md, summary_line
from .points import read_points

log = logging.getLogger(__name__)

__all__ = ["render_report"]


def _placeholder(text: str):
    fig, ax = new_fig()
    ax.axis("off")
    ax.text(
        0.5, 0.5, textwrap.fill(text, 70), ha="center", va="center", fontsize=9, color="tab:red", transform=ax.transAxes
    )
    return fig


def render_report(
    store_points: dict, rows: list[dict], out_dir, costs: dict | None = None, paper: dict | None = None
) -> list[Path]:
    """Write the campaign report: ``index.md``, ``claims.md`` and one page per figure (Figs. 3-12).

    Parameters
    ----------
    store_points : dict
        ``point name -> Published``, as :func:`liggghts_drum.campaign.store.load_store` returns
        (any object with ``.scene``, ``.summary``, ``.profile`` and ``.record`` will do), or the
        :class:`~.points.Points` read from them already (:meth:`Campaign.report_points`).
    rows : list of dict
        Claim rows with keys ``id, text, source, kind ("physics" | "input"), paper, ours, verdict,
        model, bias, procedure, note``. A row belongs to a figure's page when its ``source`` names
        the figure (or its id starts ``F<n>.``; Mellmann's ``M.*`` go with Fig. 5).
    out_dir : path
        Created if needed; the figures go to ``out_dir/figures/figNN.png`` and ``.svg``.
    costs : dict, optional
        The fresh-clone estimate (:func:`liggghts_drum.campaign.reproduce.cost_estimate`) for the
        index's cost section; the measured costs come from the points' records.
    paper : dict, optional
        The paper's scenes by point name (the campaign's); default the package's paper
        (:func:`~.points.paper_scenes`).

    Returns
    -------
    list of Path
        Every file written: ``index.md``, ``claims.md``, then per figure its page, PNG and SVG.

    Notes
    -----
    Points missing from the store are listed as "not run" on the page and on the plot; a point
    published without a profile or summary is listed as lacking data. A figure that cannot be drawn
    (unexpected data) is logged, replaced by a notice and does not stop the report.
    """
    out = Path(out_dir)
    (out / FIG_DIR).mkdir(parents=True, exist_ok=True)
    rows = list(rows or [])
    pts = read_points(store_points, paper)
    written: list[Path] = []
    pages = []
    page_files: list[Path] = []
    for spec in FIGURES:
        name = fig_name(spec.number)
        missing = [n for n in spec.points if n not in pts]
        if spec.number == 6 and any(n in pts for n in spec.points + spec.extra_points):
            missing = []  # the geometry needs one lifter point, any of them
        no_data = [
            n
            for n in spec.points + spec.extra_points
            if n in pts and (pts[n].pub.summary is None or (pts[n].profile is None and spec.number not in (6, 9, 12)))
        ]
        failed = None
        try:
            fig, page = spec.draw(pts, missing)
        except Exception as exc:  # a report page must not stop the others
            log.exception("Fig. %d could not be drawn", spec.number)
            failed = f"{type(exc).__name__}: {exc}"
            fig, page = _placeholder(f"Fig. {spec.number} could not be drawn: {failed}"), Page()
        png, svg = fs.save(fig, out / FIG_DIR / f"{name}.png")
        claims = claims_of(spec, rows)
        md = out / f"{name}.md"
        atomic_write_text(md, page_md(spec, page, missing, no_data, pts, claims, failed))
        if missing:
            log.info("Fig. %d: not run: %s", spec.number, ", ".join(missing))
        page_files += [md, png, svg]
        pages.append((spec, missing, claims))
    index = atomic_write_text(out / "index.md", index_md(rows, pages, pts, costs))
    claims_file = atomic_write_text(out / "claims.md", claims_md(rows) + "\n")
    written += [index, claims_file] + page_files
    log.info("report: %d files in %s (%s)", len(written), out, summary_line(rows))
    return written
