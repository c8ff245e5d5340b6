"""Level 3: a small drum to steady state in both engines; TVP, spin, theta and wall ratios compared.

Both runs are the same scene (reference/third2010/scenes/small.toml, shortened) through
:func:`liggghts_drum.workflow.run_scene`, analyzed by the shared post-processor with the same
settings. Trajectories are chaotic by then (level 2), so only statistics can agree: a scalar
passes when ``|LIGGGHTS - numpy| <= 3 sigma`` with ``sigma = sqrt(e_L^2 + e_N^2)`` from the
block-averaged standard errors; the TVP passes when the RMS of the per-bin ``z = dv / sigma``
over the bins both runs populate is at most 2 (short runs: few, correlated blocks, so the errors
themselves are uncertain by ~1/sqrt(2 n_blocks); 2 is loose but a wrong law shifts the TVP by many
sigma). Every run is screened for failure first (:mod:`.failure`): a failed run gives a reason,
never a profile.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import data
from ..analysis.io import AnalysisFolder, read_rows
from ..errors import RunFailure
from ..frames import dump_files, iter_frames
from ..runfolder import ANALYSIS_DIR, DUMPS_DIR
from ..scene import Scene, derive, load
from .common import Record
from .failure import run_failure

SCENE = data.scene_file("small")
N_SIGMA = 3.0
TVP_Z_RMS = 2.0
N_BLOCKS = 5
MIN_COUNT = 20


def statistics_scene(quick: bool, **overrides) -> Scene:
    settle, revs = (0.2, 0.3) if quick else (0.3, 2.0)
    return load(SCENE).replace(
        **{
            "name": "crosscheck_stats",
            "run.settle_s": settle,
            "run.revolutions": revs,
            "run.dump_interval_s": 0.02,
            **overrides,
        }
    )


def drum_run(scene: Scene, run_dir: Path, engine: str, integrator: str = "verlet") -> dict:
    """Run ``scene`` on ``engine``, screen the dumps for failure, analyze the rotating phase.

    Returns ``{"failure": reason}`` or ``{"failure": None, "summary": ..., "profile": rows}``.
    """
    from ..analysis import analyze
    from ..workflow import run_scene

    sc = scene.replace(**{"engine.name": engine, "engine.integrator": integrator})
    run_dir = Path(run_dir)
    try:
        run_scene(sc, run_dir, progress=False, analyze=False)
    except RunFailure as exc:
        return {"failure": exc.reason}
    d = derive(sc)
    dumps = dump_files(run_dir / DUMPS_DIR)
    n_rows = 2 * d.n_particles if sc.particles.shape == "clump" else d.n_particles
    why = run_failure(iter_frames(dumps), sc, n_rows)
    if why:
        return {"failure": why}
    rotating = [p for p in dumps if int(Path(p).name.split(".")[1]) >= d.settle_steps]
    try:
        summary = analyze(
            rotating,
            run_dir / ANALYSIS_DIR,
            rpm=sc.drum.rpm,
            drum_diameter_m=sc.drum.diameter_m,
            band_m=None,
            require_steady=False,
            n_blocks=N_BLOCKS,
            wall_friction=d.mu_wall,
            min_frames=5,
        )
    except (ValueError, RuntimeError) as exc:
        return {"failure": f"analysis failed: {exc}"}
    rows = []
    prof = AnalysisFolder(run_dir / ANALYSIS_DIR).profile_file
    if prof.exists():
        rows = read_rows(prof)
    return {"failure": None, "summary": summary, "profile": rows}


def tvp_z(a: list[dict], b: list[dict], key: str = "v_t_mps", err: str = "v_t_err_mps") -> tuple[float, int]:
    """RMS of the per-bin difference in combined standard errors, over bins both runs populate."""
    ib = {round(r["r_m"], 6): r for r in b}
    z = []
    for r in a:
        o = ib.get(round(r["r_m"], 6))
        # Bins with few samples have no usable block error (the profile's edges).
        if o is None or not (r.get("count", 0) >= MIN_COUNT and o.get("count", 0) >= MIN_COUNT):
            continue
        s = math.hypot(r[err], o[err])
        zz = (r[key] - o[key]) / s if s > 0 else math.nan
        if math.isfinite(zz):
            z.append(zz)
    return (float(np.sqrt(np.mean(np.square(z)))) if z else math.nan), len(z)


def scalar(summary: dict, path: str) -> tuple[float, float]:
    """A value and its block error from the summary, e.g. ``wall.velocity_ratio``."""
    node = summary
    *head, last = path.split(".")
    for k in head:
        node = node.get(k, {})
    v, e = node.get(last), node.get(last + "_err")
    return (
        float(v) if isinstance(v, (int, float)) else math.nan,
        float(e) if isinstance(e, (int, float)) else math.nan,
    )


QUANTITIES = [
    ("angle of repose (deg)", "angle_of_repose_deg", "angle_of_repose_err_deg"),
    ("wall velocity ratio", "wall.velocity_ratio", None),
    ("wall spin ratio", "wall.spin_ratio", None),
    ("wall spin / omega", "wall.spin_over_omega", None),
]


def compare(lig: dict, num: dict, case: str, level: int = 3) -> list[Record]:
    """Records comparing two drum runs (scalars within 3 sigma, TVP and spin profiles by z RMS)."""
    if lig.get("failure") or num.get("failure"):
        why = "; ".join(f"{n}: {r['failure']}" for n, r in (("LIGGGHTS", lig), ("numpy", num)) if r.get("failure"))
        return [
            Record(
                level,
                case,
                "run",
                math.nan if lig.get("failure") else 0.0,
                math.nan if num.get("failure") else 0.0,
                None,
                None,
                detail="run failed: " + why,
            )
        ]
    recs = []
    for name, key, err_key in QUANTITIES:
        if err_key:
            vl, el = lig["summary"].get(key, math.nan), lig["summary"].get(err_key, math.nan)
            vn, en = num["summary"].get(key, math.nan), num["summary"].get(err_key, math.nan)
        else:
            vl, el = scalar(lig["summary"], key)
            vn, en = scalar(num["summary"], key)
        sig = math.hypot(el, en)
        recs.append(
            Record(
                level,
                case,
                name,
                vl,
                vn,
                None,
                N_SIGMA * sig,
                f"{N_SIGMA:g} x combined block error sqrt(e_L^2 + e_N^2) = {N_SIGMA:g} x {sig:.3g}",
                relative=False,
                detail=f"block errors: LIGGGHTS {el:.3g}, numpy {en:.3g}",
            )
        )
    for name, key, err in (("TVP", "v_t_mps", "v_t_err_mps"), ("spin profile", "spin_radps", "spin_err_radps")):
        z, n = tvp_z(lig["profile"], num["profile"], key, err)
        recs.append(
            Record(
                level,
                case,
                f"{name}: RMS z over {n} bins",
                z,
                None,
                None,
                TVP_Z_RMS,
                f"RMS of dv/sqrt(e_L^2+e_N^2) <= {TVP_Z_RMS:g} (short runs: the block errors are themselves uncertain)",
                relative=False,
                verdict=("pass" if math.isfinite(z) and z <= TVP_Z_RMS else "FAIL"),
            )
        )
    return recs


def records(out_dir: Path, quick: bool) -> list[Record]:
    scene = statistics_scene(quick)
    out_dir = Path(out_dir)
    lig = drum_run(scene, out_dir / "liggghts", "liggghts")
    num = drum_run(scene, out_dir / "numpy", "numpy")
    d = derive(scene)
    case = (
        f"small drum ({d.n_particles} spheres, {scene.drum.rpm:g} rpm, {scene.run.revolutions:g} rev after "
        f"{scene.run.settle_s:g} s settling)"
    )
    recs = compare(lig, num, case)
    _plot(out_dir, lig, num)
    return recs


def _plot(out_dir: Path, lig: dict, num: dict) -> None:
    """TVP and spin of both engines with their block errors (PNG and SVG, legend below)."""
    if lig.get("failure") or num.get("failure"):
        return
    from .. import figstyle as fs

    fig, axes = fs.subplots(1, 2, figsize=(9, 3.8))
    for res, label, mk, colour in (
        (lig, "LIGGGHTS", "o", "black"),
        (num, "numpy (Verlet, LIGGGHTS law)", "s", "tab:blue"),
    ):
        p = res["profile"]
        r_m = np.array([q["r_m"] for q in p])
        for ax, key in ((axes[0], "v_t"), (axes[1], "spin")):
            unit = "mps" if key == "v_t" else "radps"
            y = [q[f"{key}_{unit}"] for q in p]
            e = [q[f"{key}_err_{unit}"] for q in p]
            fs.profile_errorbar(ax, r_m, y, e, colour=colour, marker=mk, label=label if ax is axes[0] else None)
    for ax, key in ((axes[0], "v_t_mps"), (axes[1], "spin_radps")):
        ax.set_xlabel(fs.axis_label("r_mm"))
        ax.set_ylabel(fs.axis_label(key))
    fs.legend_below([axes[0], axes[1]])
    fig.suptitle("Level 3: small drum, both engines (block errors)", fontsize=9)
    fs.save(fig, out_dir / "statistics_profiles.png")
