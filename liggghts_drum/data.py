"""Where the package's own data is: the paper's scenes and claims, and the shipped tradeoff studies.

The only module that knows the layout; every other module asks here. The data sits inside the
package as ``liggghts_drum/_data/``, found through :mod:`importlib.resources`, so a built wheel
carries it (``pyproject.toml``'s package data). In a checkout ``_data/third2010`` and
``_data/tradeoff`` (and ``_data/slipmap``) are symbolic links to ``reference/third2010`` and
``docs/tradeoff`` (and ``reference/slipmap``), the folders people edit.

What a wheel holds (only what the code reads):

* ``third2010/``: ``demo.toml`` (the default sweep), ``paper.toml`` (the paper's points as a sweep),
  ``values.toml`` (the claims), ``explanations.toml`` (measured explanations of failing claims) and
  ``scenes/*.toml`` (the reference scenes).
* ``slipmap/full.toml``, ``slipmap/quick.toml``: the slip map's sweeps (``reference/slipmap``).
* ``transfer/points.toml`` and ``transfer/scenes/*.toml``: the transfer study's points
  (``reference/transfer``; :mod:`liggghts_drum.tradeoff.transfer`).
* ``tradeoff/<study>/tradeoff.json`` and ``tradeoff/transfer/<point>/tradeoff.json``: the
  measured studies ``run/sweep --tolerance`` and ``--accuracy`` choose a model from, and fit the
  transfer of a reduced model's bias on (:mod:`liggghts_drum.biasmodel`); the tables, charts and
  per-variant folders beside them are documentation and stay in the repository.

Not the results store ``reference/third2010/results``: ``reproduce`` publishes into it, so it
belongs in a clone, not in a read-only installed package (and nothing else reads it).

A file that is missing is an :class:`~liggghts_drum.errors.SetupError` naming it (exit 2), never
a silent fallback to something else.

>>> scene_file("small").name
'small.toml'
>>> sorted(p.name for p in paper_dir().glob("*.toml"))[:2]
['demo.toml', 'explanations.toml']
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from .errors import SetupError

__all__ = [
    "STUDY_FILE",
    "data_root",
    "demo_sweep",
    "explanations_file",
    "in_checkout",
    "paper_dir",
    "paper_sweep",
    "require",
    "resolve_scene",
    "scene_file",
    "scene_names",
    "scenes_dir",
    "slipmap_sweep",
    "studies_dir",
    "study_files",
    "transfer_points",
    "values_file",
]

STUDY_FILE = "tradeoff.json"
PAPER = "third2010"
#: The transfer study's folder among the studies: one family study per point (issue 21).
TRANSFER = "transfer"


def data_root() -> Path:
    """``liggghts_drum/_data`` of the installed (or checked-out) package, as a file-system path."""
    root = files("liggghts_drum") / "_data"
    # Path(str(...)) is the folder for a package installed as files (wheel, editable, checkout);
    # a zipped install would give a path that does not exist, which require() then reports.
    return Path(str(root))


def require(path: Path, what: str) -> Path:
    """``path`` if it exists, else a SetupError naming ``what`` and where it was looked for.

    Raises
    ------
    SetupError
        The package data is missing (a wheel built without it, a checkout without its links).
    """
    if not path.exists():
        raise SetupError(
            f"{what}: {str(path)!r} is missing from the installed package — reinstall liggghts_drum "
            "(its wheel ships this file), or pass the file explicitly"
        )
    return path


def in_checkout() -> bool:
    """True in a clone (the data folders are links to the folders people edit), False in an installed
    wheel, whose data is a read-only copy: nothing may be written into it (e.g. a results store)."""
    return (data_root() / PAPER).is_symlink()


def paper_dir() -> Path:
    """The paper folder (``reference/third2010`` in a checkout): its sweeps, claims and scenes."""
    return data_root() / PAPER


def scenes_dir() -> Path:
    """The reference scenes (``reference/third2010/scenes``)."""
    return paper_dir() / "scenes"


def scene_file(name: str) -> Path:
    """One reference scene by name, e.g. ``small`` or ``base`` (the file need not exist yet)."""
    return scenes_dir() / f"{name}.toml"


def scene_names() -> list[str]:
    """The shipped reference scenes' names (what :func:`resolve_scene` accepts besides a path)."""
    return sorted(p.stem for p in scenes_dir().glob("*.toml"))


def resolve_scene(text: str | Path) -> Path:
    """A scene argument as a file: the path if it exists, else the shipped scene of that name.

    So an installed package runs ``render small`` as a checkout runs ``render
    reference/third2010/scenes/small.toml``. Neither: the path as given (loading it then names it).

    >>> resolve_scene("small") == scene_file("small")
    True
    """
    p = Path(text)
    if p.exists() or p.suffix == ".toml" or len(p.parts) > 1:
        return p
    shipped = scene_file(str(text))
    return shipped if shipped.exists() else p


def demo_sweep() -> Path:
    """The default sweep (``python -m liggghts_drum sweep``)."""
    return paper_dir() / "demo.toml"


def paper_sweep() -> Path:
    """The paper's simulations as one sweep."""
    return paper_dir() / "paper.toml"


def slipmap_sweep(quick: bool = False) -> Path:
    """The slip map's sweep (``reference/slipmap/full.toml``, or ``quick.toml``; docs/slip.md)."""
    return data_root() / "slipmap" / ("quick.toml" if quick else "full.toml")


def values_file() -> Path:
    """The paper's claims ``check`` and ``reproduce`` decide."""
    return paper_dir() / "values.toml"


def explanations_file() -> Path:
    """Measured explanations of the claims that fail."""
    return paper_dir() / "explanations.toml"


def studies_dir() -> Path:
    """The shipped tradeoff studies (``docs/tradeoff`` in a checkout)."""
    return data_root() / "tradeoff"


def transfer_points() -> Path:
    """The transfer study's points (``reference/transfer/points.toml``; its scenes in ``scenes/``)."""
    return data_root() / TRANSFER / "points.toml"


def study_files() -> list[Path]:
    """Every shipped study's ``tradeoff.json``; none at all is a SetupError.

    Model selection must never quietly run a scene as written because its evidence was not
    installed: that is what an empty list would do.
    """
    folder = require(studies_dir(), "shipped tradeoff studies")
    # the family studies, and the transfer study's points (docs/tradeoff/transfer/<point>/)
    found = sorted([*folder.glob(f"*/{STUDY_FILE}"), *folder.glob(f"{TRANSFER}/*/{STUDY_FILE}")])
    if not found:
        raise SetupError(
            f"shipped tradeoff studies: no */{STUDY_FILE} in {str(folder)!r} — reinstall liggghts_drum "
            "(its wheel ships the studies model selection reads)"
        )
    return found
