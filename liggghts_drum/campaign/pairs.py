"""A ``profiles`` claim's reduced-model bias, measured on its own pair of scenes.

A ``profiles`` claim (``F10.shape``: the 42 % TVPs with and without lifters are similar) reads the
RMS difference of two runs' TVPs (:func:`liggghts_drum.check.tvp_rms_rel`). The family rule bounds it
by each scene's own TVP error against its full model, noise included; but the claim is a difference,
and a slice's shape error that both scenes share cancels in it. Where **both** scenes are the
references of family studies that ran the same reduced model, the bias of the claim's own quantity
is measured directly, on every combination the campaign can run: reduced against reduced (each
study's twins) and reduced against as written (either way round, for a plan that reduces one scene
only), each minus the two references' value, with the two values' errors combined.

That evidence is the claim's, for the model and the studies it was measured with; it is attached to
those candidates only, and only when every pair of the claim's scenes is measured. Any other
candidate, or a claim with an unmeasured pair, keeps the family rule (nothing is transferred).
Measured for F10.shape (``benchmarks/results/issue26_pairs.md``): the per-scene bound 0.0366 against
the need 0.0333, the pair's own bound 0.0277.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from ..check import Claim, Result, is_input_claim, tvp_rms_rel
from ..overrides import RESEED_SUFFIX
from ..scene import Scene
from ..tradeoff.study import POINTS, REFERENCE, point_folder
from .results import as_results
from .store import read_point

log = logging.getLogger(__name__)

#: ``(study source, model name) -> {claim id: [(bias, error), ...]}``, what :func:`selection.choose` takes.
Evidence = dict[tuple[str, str], dict[str, list[tuple[float, float]]]]


def _study_runs(study: dict) -> tuple[Result, dict[str, list[Result]]] | None:
    """A study's reference and its finished twins by model name, read from its published ``points/``."""
    src = study.get("loaded_from")  # :func:`liggghts_drum.selection.load_study`'s
    if not src:
        return None
    folder = Path(src).parent / POINTS

    def read(variant: str) -> Result | None:
        pub = read_point(folder / point_folder(variant))
        return as_results({variant: pub})[0] if pub is not None else None

    ref = read(REFERENCE)
    if ref is None:
        return None
    twins: dict[str, list[Result]] = {}
    for row in study.get("rows") or []:
        if row.get("knob") == REFERENCE or row.get("status") != "done":
            continue
        r = read(row["variant"])
        if r is not None:
            twins.setdefault(row["variant"].removesuffix(RESEED_SUFFIX), []).append(r)
    return ref, twins


def pair_biases(ref_a: Result, twins_a: Sequence[Result], ref_b: Result, twins_b: Sequence[Result]):
    """Every runnable combination's ``(value - the references' value, combined error)``.

    Reduced against reduced, and reduced against as written either way round: a plan may reduce
    one scene of the pair only. None when the references share no slice below their surfaces.
    """
    full, full_e = tvp_rms_rel(ref_a, ref_b)
    if full is None:
        return None
    out = []
    for x, y in itertools.product([ref_a, *twins_a], [ref_b, *twins_b]):
        if x is ref_a and y is ref_b:
            continue
        v, e = tvp_rms_rel(x, y)
        if v is None:
            return None  # a combination the claim could not read: no evidence rather than part of it
        out.append((v - full, math.hypot(e, full_e)))
    return out


def pair_evidence(claims: Iterable[Claim], scenes: Mapping[str, Scene], studies: Iterable[dict]) -> Evidence:
    """The measured bias of every ``profiles`` claim whose scene pairs are all studies' references.

    ``scenes``: the paper's scenes by name (a study is a scene's when its reference has the scene's
    digest). Studies without published points (an installed wheel's, a user's) give no evidence.
    """
    studies = [s for s in studies if not s.get("transfer_role")]
    by_digest: dict[str, list[dict]] = {}
    for s in studies:
        by_digest.setdefault(str(s.get("scene_digest")), []).append(s)
    runs: dict[str, tuple | None] = {}

    def runs_of(s: dict):
        key = str(s.get("source"))
        if key not in runs:
            runs[key] = _study_runs(s)
        return runs[key]

    out: Evidence = {}
    for c in claims:
        if c.kind != "profiles" or is_input_claim(c) or c.information or len(c.scenes) < 2:
            continue
        if any(n not in scenes for n in c.scenes):
            continue
        # one study a scene (each scene's own reference), one model for all: every pair measured or none
        for chosen in itertools.product(*(by_digest.get(scenes[n].digest(), []) for n in c.scenes)):
            read = [runs_of(s) for s in chosen]
            if any(r is None for r in read):
                continue
            for model in sorted(set.intersection(*(set(r[1]) for r in read))):
                biases: list[tuple[float, float]] = []
                for i, j in itertools.combinations(range(len(chosen)), 2):
                    got = pair_biases(read[i][0], read[i][1][model], read[j][0], read[j][1][model])
                    if got is None:
                        biases = []
                        break
                    biases.extend(got)
                if not biases:
                    log.debug("%s: a pair of %s not measured for %s; the family rule bounds it", c.id, c.scenes, model)
                    continue
                for s in chosen:
                    out.setdefault((s["source"], model), {}).setdefault(c.id, []).extend(biases)
    return out
