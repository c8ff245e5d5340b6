"""Every docstring example in the package runs and prints what it says (CI runs this file)."""

import doctest
import importlib
import pkgutil

import pytest

import liggghts_drum

# __main__ runs the command line when imported
MODULES = sorted(
    m.name for m in pkgutil.walk_packages(liggghts_drum.__path__, "liggghts_drum.") if not m.name.endswith("__main__")
)


def test_the_package_has_examples_to_run():
    finder = doctest.DocTestFinder()
    with_examples = [name for name in MODULES if any(t.examples for t in finder.find(importlib.import_module(name)))]
    assert {"liggghts_drum.scene", "liggghts_drum.data"} <= set(with_examples)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(
        importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False
    )
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name} (output above)"
