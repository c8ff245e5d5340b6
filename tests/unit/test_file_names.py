"""One owner per file name: the run folder's, the solvers' and the analysis folder's names are spelled once.

``liggghts_drum.layout`` spells the run folder's subfolders (``dumps``, ``restart``, ``analysis``,
``paraview``) and the names the solvers write in them (``dump.<step>.txt``, ``restart.<step>.bin``,
``state.<step>.npz``, their patterns, ``initial_placed.txt``, ``dump.columns``, ``superseded-<step>``,
the deck's VTK and mesh dumps, the deck ``in.liggghts`` / ``in.resume.<step>.liggghts`` and LIGGGHTS'
logs ``log.liggghts`` / ``log.resume.<step>.liggghts``); the deck renders them into the LIGGGHTS
input, so no template spells them either.
``liggghts_drum.runfolder`` spells ``summary.json`` (its done rule reads it);
``liggghts_drum.analysis.io`` the analysis folder's other files (``profile.csv``, ``timeseries.csv``,
``wall_arc.csv``, ``snapshot.npz``) and holds their one reader and writer. Every other module names
them through those (``RunFolder.dumps_dir``, ``layout.dump_name``, ``AnalysisFolder.profile_file``, the
constants). Read from the source (``ast``), docstrings and comments aside, like tests/unit/test_layers.py.
"""

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "liggghts_drum"
LAYOUT = PACKAGE / "layout.py"
OWNERS = {PACKAGE / "runfolder.py", PACKAGE / "analysis" / "io.py"}
TEMPLATES = PACKAGE / "templates"
FILES = ("summary.json", "profile.csv", "timeseries.csv", "wall_arc.csv", "snapshot.npz")
FOLDERS = {"dumps", "restart", "analysis", "paraview"}
#: The solvers' file names in a run folder as a module would spell them: a pattern, a regex, an
#: f-string (read with ``{}`` for its fields), or a subfolder in a path.
SOLVER_NAMES = re.compile(
    r"(dump|restart|state)(\.\*|\\\.|\.\{)|(grains|drum)\.\*"
    r"|dump\.columns|superseded-|restart_forced|initial_placed|(dumps|restart)/"
    r"|\b(in|log)(\.resume\.\{\}|\*)?\.liggghts\b|\bdmp pad +\d"
)
#: The same in a template: any of those, or a dump's step padding spelled as a number.
TEMPLATE_NAMES = re.compile(SOLVER_NAMES.pattern + r"|\bpad +\d")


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


def _strings(tree):
    """Every string the module spells (docstrings aside), an f-string as its text with ``{}`` for its fields."""
    docs = _docstrings(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            yield node.lineno, node.value
        elif isinstance(node, ast.JoinedStr):
            text = "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.values)
            yield node.lineno, text


def _solver_names(tree) -> list[tuple[int, str]]:
    return [(line, text) for line, text in _strings(tree) if SOLVER_NAMES.search(text)]


def spelled_outside_owners() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == LAYOUT or "_data" in path.parts:
            continue
        tree = ast.parse(path.read_text())
        where = path.relative_to(PACKAGE.parent)
        if path not in OWNERS:
            found += [f"{where}:{line}: {name}" for line, text in _strings(tree) for name in FILES if name in text]
        found += [f"{where}:{c.lineno}: {c.value!r} as a path" for c in _folder_uses(tree)]
        found += [f"{where}:{line}: {text!r}" for line, text in _solver_names(tree)]
    return found


def spelled_in_templates() -> list[str]:
    found = []
    for path in sorted(TEMPLATES.glob("*.j2")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if (m := TEMPLATE_NAMES.search(line.split("#", 1)[0])) is not None:
                found.append(f"{path.name}:{n}: {m.group(0)!r} in {line.strip()!r}")
    return found


def test_no_module_outside_the_owners_spells_the_run_and_analysis_file_names():
    assert not spelled_outside_owners()


def test_no_template_spells_the_run_folder_names():
    """The deck's names come from the layout as render variables (``layout.deck_names``)."""
    assert sorted(TEMPLATES.glob("*.j2")) and not spelled_in_templates()


def test_the_check_sees_a_literal():
    tree = ast.parse('p = run_dir / "dumps"\nq = Path("analysis")\nr = ("restart", "dumps")\ns = "x/profile.csv"\n')
    assert len(list(_folder_uses(tree))) == 4
    assert not list(_folder_uses(ast.parse('summary = {"dumps": files}\nmode = "analysis"\n')))


def test_the_check_sees_a_solver_name_however_spelled():
    spelled = [
        'p.glob("restart.*.bin")',
        'f"dump.{step:010d}.txt"',
        're.compile(r"state\\.(\\d+)\\.npz$")',
        'f"restart.{step}.bin"',
        'msg = "a run folder with dumps/dump.*.txt"',
        'd / f"superseded-{step}"',
        'COLUMNS = "dump.columns"',
        'launcher.command(deck, "log.liggghts")',
        'run_dir.glob("log*.liggghts")',
        'f"in.resume.{resume.step}.liggghts"',
        "f'dump_modify     dmp pad 10 first yes'",
    ]
    assert not [s for s in spelled if not _solver_names(ast.parse(s))]
    quiet = [
        '"""A docstring may say dumps/dump.*.txt."""',
        'x = "restart"',
        'log.info("restarting from %s", p)',
        "import liggghts_drum.liggghts.runner",
        'mod = "liggghts_drum.liggghts"',
    ]
    assert not [s for s in quiet if _solver_names(ast.parse(s))]
    assert TEMPLATE_NAMES.search("write_restart   restart/restart.{{ end_step }}.bin")
    assert TEMPLATE_NAMES.search("dump_modify     dmp pad 10")
    assert not TEMPLATE_NAMES.search("dump            dmp grains custom {{ d.dump_every_steps }} {{ dump_file }}")
