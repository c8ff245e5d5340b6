"""Layers point down: no module below the sweep layer imports one above it, even inside a function.

The layers (docs/architecture.md): scene → deck → engines/run → frames → analysis → plots, with
workflow (one scene start to finish), selection (model = auto) and data below the sweep layer;
then sweep · check · crosscheck · tradeoff; then campaign; then the command line. Imports are read
from the source (``ast``), so a lazy import inside a function counts like one at the top.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "liggghts_drum"
UPPER = {"sweep", "check", "crosscheck", "tradeoff", "campaign", "slipmap", "cli", "__main__"}
# No upward edge is allowed (the last one, selection -> campaign.adequacy for --accuracy, is gone:
# the rule in physical units lives in selection and campaign.adequacy re-exports it).
ALLOWED: set[tuple[str, str]] = set()


def _module(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports() -> set[tuple[str, str]]:
    """(importer, imported) for every import of a liggghts_drum module in the package's source."""
    edges = set()
    for path in PACKAGE.rglob("*.py"):
        if "_data" in path.parts:
            continue
        mod = _module(path)
        pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                edges.add((mod, target))
            elif isinstance(node, ast.Import):
                edges.update((mod, a.name) for a in node.names)
    return {(a, b) for a, b in edges if b.startswith("liggghts_drum")}


def _layer(mod: str) -> str:
    return mod.split(".")[1] if "." in mod else ""


def test_nothing_below_the_sweep_layer_imports_upwards():
    up = sorted((a, b) for a, b in imports() if _layer(a) not in UPPER and _layer(b) in UPPER and (a, b) not in ALLOWED)
    assert not up, up


def test_the_sweep_layer_does_not_import_tradeoff_or_campaign():
    # the old circle: workflow -> tradeoff -> sweep -> workflow (model selection lived in tradeoff)
    bad = sorted((a, b) for a, b in imports() if _layer(a) == "sweep" and _layer(b) in {"tradeoff", "campaign", "cli"})
    assert not bad, bad


def test_model_selection_is_below_the_sweep_layer_and_keeps_its_names():
    from liggghts_drum import selection, tradeoff, workflow
    from liggghts_drum.tradeoff import select

    assert tradeoff.choose_model is select.choose_model is selection.choose_model
    assert workflow.select_model is selection.select_model
    assert {b for a, b in imports() if a == "liggghts_drum.selection"} <= {
        "liggghts_drum",
        "liggghts_drum.biasmodel",  # the bias of a reduced model over the groups (issue 21), below sweep too
        "liggghts_drum.data",
        "liggghts_drum.errors",
        "liggghts_drum.overrides",
        "liggghts_drum.scene",
    }


def test_the_accuracy_rule_is_below_the_sweep_layer_and_keeps_its_campaign_names():
    from liggghts_drum import selection
    from liggghts_drum.campaign import adequacy

    for name in ("Need", "Candidate", "candidates", "judge", "choose", "parse_accuracy", "DEFAULT_FRACTION"):
        assert getattr(adequacy, name) is getattr(selection, name), name
    assert not [b for a, b in imports() if a == "liggghts_drum.selection" and _layer(b) in UPPER]


def test_check_is_below_the_campaign():
    # the old circle: campaign -> check at the top, check.from_store -> campaign.store in a function;
    # the store lookup is the campaign's (campaign.store.store_results), handed to check by the CLI
    bad = sorted(b for a, b in imports() if a == "liggghts_drum.check" and _layer(b) in {"campaign", "slipmap", "cli"})
    assert not bad, bad
