"""Speed against accuracy: ``python -m liggghts_drum tradeoff [SCENE] [-o DIR] [--quick]``.

Modules: :mod:`.study` (reference + one-knob variants as scene overrides), :mod:`.runner` (the
variants as sweep-workspace points, resumable), :mod:`.metrics` (cost and error against the
reference, normalised by the combined block errors), :mod:`.report` (Pareto front, CSV, charts),
:mod:`.select` (``choose_model``: the cheapest variant within a tolerance). See docs/tradeoff.md.
"""

from __future__ import annotations

from .select import choose_model, default_studies, load_study, scene_kind
from .study import FULL, QUICK, Design, Variant, apply_overrides, build_variants

__all__ = [
    "Design",
    "FULL",
    "QUICK",
    "Variant",
    "apply_overrides",
    "build_variants",
    "choose_model",
    "command",
    "default_studies",
    "load_study",
    "scene_kind",
]


def command(*args, **kwargs) -> int:
    from .cli import command as _command

    return _command(*args, **kwargs)
