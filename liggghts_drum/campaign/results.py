"""The results store's points as :class:`~liggghts_drum.check.Result` s, which ``check`` and the campaign decide on.

Apart from :mod:`.store` because the store sits below ``check`` (the tradeoff studies and the slip map
keep their points in its layout), and these build ``check``'s results from it: the campaign's floor.
"""

from __future__ import annotations

from pathlib import Path

from ..check import Result
from ..scene import Scene, derive
from .store import Published, load_store


def as_results(published: dict[str, Published], scenes: dict[str, Scene] | None = None) -> list[Result]:
    """Published points (by name, :func:`.store.load_store`) as :class:`~liggghts_drum.check.Result` s.

    Each stands for its point by name; ``scenes`` (the catalogue) supplies the paper scene when the
    record's digest matches it (a point published for another version of the paper scene is left out).
    """
    out = []
    for name, pub in published.items():
        paper_scene = (scenes or {}).get(name)
        if scenes is not None and (paper_scene is None or paper_scene.digest() != pub.record.get("paper_digest")):
            continue
        run = {"status": "ok", "derived": pub.record.get("derived") or derive(pub.scene).to_dict()}
        out.append(
            Result(
                pub.path,
                pub.scene,
                run,
                pub.summary,
                pub.profile,
                point=name,
                paper_scene=paper_scene or pub.scene,
                model=pub.model,
            )
        )
    return out


def store_results(store: str | Path, scenes: dict[str, Scene] | None = None) -> list[Result]:
    """The published points below ``store`` as results (what ``check STORE`` reads besides run folders)."""
    return as_results(load_store(store), scenes)
