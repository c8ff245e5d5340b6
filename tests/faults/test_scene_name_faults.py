"""Class: a shipped scene's name is accepted where a scene path is expected (issue 24 § 4).

An installed wheel has no ``reference/third2010/scenes/`` to point at, so ``render small`` failed;
``data.resolve_scene`` is the one rule (an existing path wins, else a shipped scene of that name),
and an unknown name is one line listing the names, exit 2.
"""

import sys

from proc import run

from liggghts_drum import data


def test_a_name_resolves_to_the_shipped_scene_and_a_path_wins(tmp_path):
    assert data.resolve_scene("small") == data.scene_file("small")
    mine = tmp_path / "small"
    mine.write_text("")
    assert data.resolve_scene(mine) == mine
    assert data.resolve_scene("nosuch.toml").name == "nosuch.toml"  # a path, named as given when loaded


def test_render_by_name_from_anywhere_and_unknown_names_listed(tmp_path):
    res = run([sys.executable, "-m", "liggghts_drum", "render", "small", "-o", tmp_path / "deck"], cwd=tmp_path)
    assert (tmp_path / "deck" / "in.liggghts").exists() and res.stdout.startswith("small: 300 spheres")
    bad = run([sys.executable, "-m", "liggghts_drum", "render", "nosuch", "-o", tmp_path / "x"], cwd=tmp_path, ok=(2,))
    (line,) = bad.stderr.splitlines()
    assert line.startswith("error: scene: 'nosuch'") and "small" in line and "base" in line
    assert not (tmp_path / "x").exists()
    helptext = run([sys.executable, "-m", "liggghts_drum", "run", "--help"]).stdout
    assert "shipped scene" in helptext and "f26_mu0.7" in helptext.replace("\n", " ").replace("  ", "")
