"""Layers point down: a module imports only from its own floor and the floors below, inside functions too.

The floors are docs/architecture.md's table (§ Floors), the one place they are defined: this test
reads it, checks that it names every module of the package and nothing else, and fails on any
import that points up a floor unless :data:`ALLOWED` names it, with why. Imports are read from the
source (``ast``), so a lazy import inside a function counts like one at the top.
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "liggghts_drum"
ARCHITECTURE = ROOT / "docs" / "architecture.md"

# Imports that point up a floor, each with why it is not gone yet; none today (the last,
# deck.render -> runfolder, went when the set-up check moved into Engine.check and the deck became
# a pure writer). An entry whose import is gone fails (test_every_allowed_upward_import_is_still_there).
ALLOWED: dict[tuple[str, str], str] = {}


def _module(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources() -> dict[str, Path]:
    return {_module(p): p for p in PACKAGE.rglob("*.py") if "_data" not in p.parts}


def imports() -> set[tuple[str, str]]:
    """(importer, imported) for every import of a liggghts_drum module in the package's source.

    ``from . import data`` counts as an import of ``liggghts_drum.data``, not of the package.
    """
    sources = _sources()
    edges = set()
    for mod, path in sources.items():
        pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    edges.add((mod, sub if sub in sources else target))
            elif isinstance(node, ast.Import):
                edges.update((mod, a.name) for a in node.names)
    return {(a, b) for a, b in edges if b == "liggghts_drum" or b.startswith("liggghts_drum.")}


def floors() -> dict[str, int]:
    """docs/architecture.md's table: ``liggghts_drum.<name>`` -> its floor."""
    text = ARCHITECTURE.read_text()
    section = text[text.index("## Floors") :]
    rows = re.findall(r"^\| (\d+) \| `([\w.]+)` \|", section, flags=re.MULTILINE)
    assert rows, "docs/architecture.md § Floors has no table"
    out: dict[str, int] = {}
    for floor, name in rows:
        full = name if name == "liggghts_drum" else f"liggghts_drum.{name}"
        assert full not in out, f"docs/architecture.md names {name} twice"
        out[full] = int(floor)
    return out


def floor_of(mod: str, table: dict[str, int]) -> int:
    """The floor of the longest row that is ``mod`` or a package holding it."""
    parts = mod.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in table:
            return table[".".join(parts[:n])]
    raise AssertionError(f"{mod} is on no floor: give it a row in docs/architecture.md § Floors")


def test_the_floor_table_names_every_module_and_nothing_else():
    table, sources = floors(), _sources()
    missing = sorted(m for m in sources if not any(m == r or m.startswith(r + ".") for r in table))
    assert not missing, f"modules without a row in docs/architecture.md § Floors: {missing}"
    unknown = sorted(r for r in table if r not in sources)
    assert not unknown, f"docs/architecture.md § Floors names what does not exist: {unknown}"
    top = {m.split(".")[1] for m in sources if "." in m}
    assert top <= {r.split(".")[1] for r in table if "." in r}  # every top-level module or package by name


def test_no_import_points_up_a_floor():
    table = floors()
    up = sorted(
        (a, b, floor_of(a, table), floor_of(b, table))
        for a, b in imports()
        if floor_of(b, table) > floor_of(a, table) and (a, b) not in ALLOWED
    )
    assert not up, "imports pointing up (importer, imported, its floor, their floor): " + repr(up)


def test_every_allowed_upward_import_is_still_there():
    table, edges = floors(), imports()
    for a, b in ALLOWED:
        assert (a, b) in edges, f"{a} -> {b} is gone: delete it from ALLOWED"
        assert floor_of(b, table) > floor_of(a, table), f"{a} -> {b} no longer points up: delete it from ALLOWED"


def test_the_sweep_layer_does_not_import_its_own_floor():
    # the old circle: workflow -> tradeoff -> sweep -> workflow (model selection lived in tradeoff)
    table = floors()
    sweep = table["liggghts_drum.sweep"]
    bad = sorted(
        (a, b)
        for a, b in imports()
        if a.startswith("liggghts_drum.sweep")
        and floor_of(b, table) == sweep
        and not b.startswith("liggghts_drum.sweep")
    )
    assert not bad, bad


def test_no_library_module_defines_command_line_arguments():
    # every command's options are the command line's (liggghts_drum/cli/): a library module takes values
    table = floors()
    cli = table["liggghts_drum.cli"]
    for mod, path in _sources().items():
        if floor_of(mod, table) < cli:
            assert "add_argument(" not in path.read_text(), mod


def test_model_selection_is_below_the_sweep_layer():
    table = floors()
    assert floor_of("liggghts_drum.selection", table) < table["liggghts_drum.sweep"]
    assert {b for a, b in imports() if a == "liggghts_drum.selection"} <= {
        "liggghts_drum.biasmodel",  # the bias of a reduced model over the groups, below sweep too
        "liggghts_drum.data",
        "liggghts_drum.errors",
        "liggghts_drum.groups",
        "liggghts_drum.overrides",
        "liggghts_drum.scene",
    }


def test_the_accuracy_rule_is_below_the_sweep_layer_and_keeps_its_campaign_names():
    from liggghts_drum import selection
    from liggghts_drum.campaign import adequacy

    for name in ("Need", "Candidate", "candidates", "judge", "choose", "parse_accuracy", "DEFAULT_FRACTION"):
        assert getattr(adequacy, name) is getattr(selection, name), name


def test_the_frames_and_report_packages_point_down_inside():
    # frames: frame <- text, codec <- binary <- files <- the face; bodies beside, on frame alone.
    # campaign.report: labels <- points <- figures <- pages <- the face (render_report).
    order = {
        "liggghts_drum.frames": ["frame", "text", "codec", "binary", "files", "bodies", ""],
        "liggghts_drum.campaign.report": ["labels", "points", "figures", "pages", ""],
    }
    for pkg, floors in order.items():
        rank = {(f"{pkg}.{m}" if m else pkg): i for i, m in enumerate(floors)}
        assert {a for a, _ in imports() if a == pkg or a.startswith(pkg + ".")} <= set(rank), pkg
        up = sorted((a, b) for a, b in imports() if a in rank and b in rank and rank[b] >= rank[a])
        assert not up, up
    assert {b for a, b in imports() if a == "liggghts_drum.frames.bodies"} == {"liggghts_drum.frames.frame"}


def test_check_is_below_the_campaign():
    # the old circle: campaign -> check at the top, check.from_store -> campaign.store in a function;
    # the store lookup is the campaign's (campaign.results.store_results), handed to check by the CLI
    upper = ("liggghts_drum.campaign", "liggghts_drum.slipmap", "liggghts_drum.cli")
    bad = sorted(b for a, b in imports() if a == "liggghts_drum.check" and b.startswith(upper))
    assert not bad, bad
