"""One owner per file name: the run folder's and the analysis folder's names are spelled in one place.

``liggghts_drum.runfolder`` spells the run folder's subfolders (``dumps``, ``restart``, ``analysis``,
``paraview``) and ``summary.json`` (its done rule reads it); ``liggghts_drum.analysis.io`` the
analysis folder's other files (``profile.csv``, ``timeseries.csv``, ``wall_arc.csv``, ``snapshot.npz``)
and holds their one reader and writer. Every other module names them through those two
(``RunFolder.dumps_dir``, ``AnalysisFolder.profile_file``, the constants). Read from the source
(``ast``), docstrings and comments aside, like tests/unit/test_layers.py.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "liggghts_drum"
OWNERS = {PACKAGE / "runfolder.py", PACKAGE / "analysis" / "io.py"}
FILES = ("summary.json", "profile.csv", "timeseries.csv", "wall_arc.csv", "snapshot.npz")
FOLDERS = {"dumps", "restart", "analysis", "paraview"}


def _docstrings(tree) -> set[int]:
    return {
        id(node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)
    }


def _folder_uses(tree):
    """String constants naming a run-folder subfolder as a path: ``x / "dumps"``, ``Path("dumps")``,
    or a collection of two or more of those names."""
    for node in ast.walk(tree):
        cands = []
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            cands = [node.left, node.right]
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if name in ("Path", "joinpath", "PurePath"):
                cands = list(node.args)
        elif isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            named = [e for e in node.elts if isinstance(e, ast.Constant) and e.value in FOLDERS]
            cands = named if len(named) >= 2 else []
        for c in cands:
            if isinstance(c, ast.Constant) and c.value in FOLDERS:
                yield c


def spelled_outside_owners() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path in OWNERS or "_data" in path.parts:
            continue
        tree = ast.parse(path.read_text())
        docs = _docstrings(tree)
        where = path.relative_to(PACKAGE.parent)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
                found += [f"{where}:{node.lineno}: {name}" for name in FILES if name in node.value]
        found += [f"{where}:{c.lineno}: {c.value!r} as a path" for c in _folder_uses(tree)]
    return found


def test_no_module_outside_the_owners_spells_the_run_and_analysis_file_names():
    assert not spelled_outside_owners()


def test_the_check_sees_a_literal():
    tree = ast.parse('p = run_dir / "dumps"\nq = Path("analysis")\nr = ("restart", "dumps")\ns = "x/profile.csv"\n')
    assert len(list(_folder_uses(tree))) == 4
    assert not list(_folder_uses(ast.parse('summary = {"dumps": files}\nmode = "analysis"\n')))
