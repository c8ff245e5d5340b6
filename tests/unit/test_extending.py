"""docs/extending.md's worked example is code that runs: its python block, executed as written."""

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "extending.md"


def _python_blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", DOC.read_text(), flags=re.M | re.S)


def test_the_worked_example_runs_and_reads_the_known_answer():
    (code,) = _python_blocks()
    namespace: dict = {"__name__": "extending_example"}
    exec(compile(code, str(DOC), "exec"), namespace)
    res = namespace["results"]
    assert abs(res.velocity_fraction - 0.5) < 1e-6 and abs(res.spin_fraction - 0.5) < 1e-6
    assert res.velocity_fraction_err < 1e-6  # rigid rotation: every frame reads the same


def test_the_example_analysis_tells_rigid_rotation_from_half_speed(tmp_path):
    (code,) = _python_blocks()
    namespace: dict = {"__name__": "extending_example"}
    exec(compile(code, str(DOC), "exec"), namespace)
    ns = namespace
    rng = ns["np"].random.default_rng(2)

    def full_speed(k: int) -> dict:
        bed = ns["segment_bed"](300, rng)
        bed.update(ns["rigid_fields"](bed, ns["omega_radps"]))
        return bed

    dump = tmp_path / "dump.full.txt"
    ns["write_bed_dump"](dump, 3, full_speed)
    res = ns["RotationFraction"](ns["geometry"]).run(ns["iter_frames"]([dump])).results
    assert abs(res.velocity_fraction - 1.0) < 1e-6 and abs(res.spin_fraction - 1.0) < 1e-6


def test_readme_links_the_guide():
    assert "docs/extending.md" in (DOC.parents[1] / "README.md").read_text()
