"""Issue 22 §4: which part of the base case's +1.3° in θ the paper's integrator and contact law explain.

Not a timed benchmark: the measurement behind docs/third2010/theta.md, "The base case, f ≈ 42 %:
the model terms". The paper integrates with Adams–Bashforth 3 at dt ≤ t_col/30 and writes its
contact law as eqs. (2)–(3); the decks run LIGGGHTS' velocity Verlet and ``hooke/stiffness``. The
numpy engine has both integrators and both laws, so each difference is one run apart on the same
bed (a 5 d_p periodic slice of ``base``, 1,912 spheres, same seed and initial state):

====  ========  ==========  =========  ==========================================
run   engine    integrator  law        dt
====  ========  ==========  =========  ==========================================
L10   liggghts  verlet      liggghts   t_col/10 (ties the slice to the base family)
V10   numpy     verlet      liggghts   t_col/10 (the numpy engine against L10)
P10   numpy     verlet      paper      t_col/10 (law, at the project's dt)
V30   numpy     verlet      liggghts   t_col/30 (dt, at the paper's dt)
A30   numpy     ab3         liggghts   t_col/30 (integrator: A30 − V30)
PA30  numpy     ab3         paper      t_col/30 (the paper's model: law and integrator)
M10   liggghts  verlet      liggghts   t_col/10, monodisperse (the size distribution, eq. (4))
====  ========  ==========  =========  ==========================================

Usage::

    python benchmarks/theta_model_terms.py scenes DIR          # write DIR/<run>.toml
    python benchmarks/theta_model_terms.py run DIR [-j 2]      # run (or resume) what is not done
    python benchmarks/theta_model_terms.py table DIR [--json OUT] [--md OUT]

``run`` calls ``python -m liggghts_drum run`` per scene (resumable from its restart files); a run
that fails is reported and the others go on. ``table`` reads each run's ``analysis/summary.json``
and gives θ by every definition with its block error, the wall velocity ratio, and each term's
difference with the combined error.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from liggghts_drum import data
from liggghts_drum.analysis.io import AnalysisFolder
from liggghts_drum.overrides import knob_overrides
from liggghts_drum.runfolder import RunFolder
from liggghts_drum.scene import apply_overrides, dumps_toml, load

log = logging.getLogger("theta_model_terms")

SLICE_DP = 5.0
PAPER_THETA_DEG = 27.4
#: run name -> (engine, integrator, contact law, dt / t_col)
RUNS = {
    "L10": ("liggghts", "verlet", "liggghts", 1 / 10),
    "V10": ("numpy", "verlet", "liggghts", 1 / 10),
    "P10": ("numpy", "verlet", "paper", 1 / 10),
    "V30": ("numpy", "verlet", "liggghts", 1 / 30),
    "A30": ("numpy", "ab3", "liggghts", 1 / 30),
    "PA30": ("numpy", "ab3", "paper", 1 / 30),
    "M10": ("liggghts", "verlet", "liggghts", 1 / 10),
}
#: runs that differ from the base case in more than the engine knobs: run name -> dotted overrides
EXTRA = {"M10": {"particles.d_min_ratio": 1.0, "particles.d_max_ratio": 1.0}}
#: term -> (run, minus run, what it isolates)
TERMS = {
    "numpy engine vs LIGGGHTS": ("V10", "L10", "same model, two codes (should be 0)"),
    "contact law at t_col/10": ("P10", "V10", "eqs. (2)-(3) against hooke/stiffness, Verlet"),
    "dt t_col/30 vs t_col/10": ("V30", "V10", "Verlet, LIGGGHTS law"),
    "integrator at t_col/30": ("A30", "V30", "AB3 against Verlet, LIGGGHTS law"),
    "contact law at t_col/30, AB3": ("PA30", "A30", "eqs. (2)-(3) against hooke/stiffness, AB3"),
    "AB3 at t_col/30 vs the decks'": ("A30", "L10", "integrator, dt and code together, LIGGGHTS law"),
    "paper's model vs the decks'": ("PA30", "L10", "AB3 + eqs. (2)-(3) at t_col/30 against LIGGGHTS"),
    "size distribution": ("L10", "M10", "eq. (4), d 0.95-1.05 d_p, against monodisperse"),
}
DEFINITIONS = ("surface_fit_central60", "surface_fit_full_chord", "end_chord", "centroid")


def write_scenes(out: Path) -> list[Path]:
    """Write one scene per run into ``out`` (the base case's 5 d_p slice, varied as ``RUNS``)."""
    base = load(data.scene_file("base"))
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (engine, integrator, law, dt) in RUNS.items():
        o = knob_overrides(base, {"slice_dp": SLICE_DP, "dt_fraction": dt})
        o |= {"name": f"base_slice5_{name}", "engine.name": engine, "engine.integrator": integrator}
        o |= {"engine.contact_law": law} | EXTRA.get(name, {})
        path = out / f"{name}.toml"
        text = dumps_toml(apply_overrides(base, o))
        if path.exists() and path.read_text() != text:
            raise SystemExit(f"error: {path} exists with another scene; remove it or use another folder")
        path.write_text(text)
        paths.append(path)
    return paths


def _run_one(scene: Path) -> tuple[str, int]:
    folder = scene.with_suffix("")
    if RunFolder(folder).done():
        return scene.stem, 0
    cmd = [sys.executable, "-m", "liggghts_drum", "run", str(scene), "-o", str(folder), "-q", "--no-vtk"]
    log.info("running %s", " ".join(cmd))
    with open(scene.with_suffix(".log"), "a") as out:
        rc = subprocess.call(cmd, stdout=out, stderr=subprocess.STDOUT)
    log.info("%s ended with exit status %d", scene.stem, rc)
    return scene.stem, rc


def run_all(out: Path, jobs: int) -> int:
    """Run (or resume) every scene of ``out`` not done yet (:meth:`RunFolder.done`), longest first."""
    scenes = sorted(out.glob("*.toml"), key=lambda p: RUNS.get(p.stem, ("", "", "", 1))[3])
    with ThreadPoolExecutor(jobs) as pool:
        results = list(pool.map(_run_one, scenes))
    failed = [n for n, rc in results if rc]
    if failed:
        log.error("failed or interrupted: %s (run again to resume)", ", ".join(failed))
    return 1 if failed else 0


def _row(folder: Path) -> dict | None:
    run = RunFolder(folder)
    if not run.done():
        return None
    s = AnalysisFolder(run.analysis_dir).read_summary()
    t = s["theta_definitions"]
    row = {d: (t[f"{d}_deg"], t[f"{d}_err_deg"]) for d in DEFINITIONS}
    row["wall_velocity_ratio"] = (s["wall"]["velocity_ratio"], s["wall"]["velocity_ratio_err"])
    row["regime"] = s["regime"]
    row["cpu_s"] = run.record()["cpu_s"]
    row["n_frames"] = s["n_frames"]
    return row


def table(out: Path) -> dict:
    """θ by definition per run and each term's difference (value, combined block error)."""
    rows = {name: _row(out / name) for name in RUNS}
    terms = {}
    for term, (a, b, what) in TERMS.items():
        if rows[a] is None or rows[b] is None:
            continue
        terms[term] = {"runs": [a, b], "isolates": what}
        for d in DEFINITIONS + ("wall_velocity_ratio",):
            (va, ea), (vb, eb) = rows[a][d], rows[b][d]
            terms[term][d] = (va - vb, math.hypot(ea, eb))
    return {"paper_theta_deg": PAPER_THETA_DEG, "runs": RUNS, "rows": rows, "terms": terms}


def markdown(result: dict) -> str:
    """The two tables of docs/third2010/theta.md from :func:`table`'s result."""
    heads = ["central 60 %", "full chord", "end chord", "centroid", "wall v/ωR"]
    keys = DEFINITIONS + ("wall_velocity_ratio",)
    lines = ["| run | engine, integrator, law, dt | " + " | ".join(heads) + " | regime | CPU s |"]
    lines.append("|" + "---|" * (len(heads) + 4))
    for name, row in result["rows"].items():
        e, i, law, dt = result["runs"][name]
        what = f"{e}, {i}, {law}, t_col/{round(1 / dt)}"
        if row is None:
            lines.append(f"| {name} | {what} |" + " not run |" * (len(heads) + 2))
            continue
        vals = [
            f"{row[k][0]:.3f} ± {row[k][1]:.3f}" if k == keys[-1] else f"{row[k][0]:.2f} ± {row[k][1]:.2f}"
            for k in keys
        ]
        cpu = f"{row['cpu_s']:.0f}" if row["cpu_s"] else "–"
        lines.append(f"| {name} | {what} | " + " | ".join(vals) + f" | {row['regime']} | {cpu} |")
    lines += ["", "| term | runs | " + " | ".join(f"Δ {h}" for h in heads) + " |", "|" + "---|" * (len(heads) + 2)]
    for term, t in result["terms"].items():
        vals = [f"{t[k][0]:+.3f} ± {t[k][1]:.3f}" if k == keys[-1] else f"{t[k][0]:+.2f} ± {t[k][1]:.2f}" for k in keys]
        lines.append(f"| {term} | {t['runs'][0]} − {t['runs'][1]} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("action", choices=["scenes", "run", "table"])
    p.add_argument("folder", type=Path)
    p.add_argument("-j", "--jobs", type=int, default=2)
    p.add_argument("--json", type=Path)
    p.add_argument("--md", type=Path)
    a = p.parse_args(argv)
    if a.action == "scenes":
        for path in write_scenes(a.folder):
            log.info("wrote %s", path)
        return 0
    if a.action == "run":
        return run_all(a.folder, a.jobs)
    result = table(a.folder)
    text = markdown(result)
    if a.json:
        a.json.write_text(json.dumps(result, indent=1) + "\n")
    if a.md:
        a.md.write_text(text)
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
