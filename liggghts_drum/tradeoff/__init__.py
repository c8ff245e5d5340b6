"""Speed against accuracy: ``python -m liggghts_drum tradeoff [SCENE] [-o DIR] [--quick]``.

Modules: :mod:`.study` (reference + one-knob variants as scene overrides), :mod:`.runner` (the
variants as sweep-workspace points, resumable), :mod:`.metrics` (cost and error against the
reference, normalised by the combined block errors), :mod:`.report` (Pareto front, CSV, charts),
:mod:`.cli` (what the command does: write, publish, requantify), :mod:`.transfer` (the transfer
study). Choosing a variant from a study (``choose_model``) is :mod:`liggghts_drum.selection`'s,
below the sweep layer. See docs/tradeoff.md.
"""

from __future__ import annotations

from .study import FULL, QUICK, Design, Variant, apply_overrides, build_variants

__all__ = [
    "Design",
    "FULL",
    "QUICK",
    "Variant",
    "apply_overrides",
    "build_variants",
    "command",
]


def command(*args, **kwargs) -> int:
    from .cli import command as _command

    return _command(*args, **kwargs)
