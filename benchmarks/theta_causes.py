"""Issue 11 item 8: why θ (and the fill level) differ from Third et al. (2010) — measurements.

Not a timed benchmark: the helper behind docs/third2010/theta.md. It reads finished run folders
(the shared analysis is run on them if they have no summary yet) and prints, per run,

* θ by each definition of ``analysis.surface.THETA_DEFINITIONS`` with block errors,
* the fill level by each definition (``fill_level_definitions``) and ε,
* the wall-contact velocity ratio and spin, the regime, frames averaged, CPU of the run,

and, with ``--extra``, a second pass over the steady frames measuring what the summary does
not hold:

* ``eps_wet``: the half-angle of the wetted wall arc, (ψ_hi − ψ_lo)/2 with
  ``surface_end_angles`` (the ends of the outermost wall layer), and the fill level a circular
  segment of that half-angle would have;
* the mean free-surface height profile across the chord in the frame of the mean θ
  (column medians of the top layer, as in the θ fit), and the local slope in five stretches
  of the chord: where the surface is steepest and how curved it is;
* θ per third of the steady frames (drift, memory of the initial packing);
* ``eps_centroid``: the half-angle of the circular segment whose centroid lies as far from the
  axis as the bed's mass centre (the centroid definition's own ε), and its fill level.

Usage (analysis at low priority, as the brief asks)::

    nice -n 10 .venv/bin/python benchmarks/theta_causes.py RUN_DIR... [--extra] [--json OUT]

Cause (c), the initial packing: run a scene on LIGGGHTS from a random gas instead of the FCC
lattice of ``deck.initial.generate`` (same sizes, same seed; positions by random sequential
addition over the whole drum, so the bed rains down and settles from a disordered state)::

    nice -n 0 .venv/bin/python benchmarks/theta_causes.py --run-random-initial SCENE.toml OUT_DIR

(``deck.initial.generate`` is replaced for this process only; no library code is changed.)

A run folder is a directory with ``scene.toml`` and ``dumps/`` (and ``analysis/summary.json``
once analysed); a directory with only ``analysis/summary.json`` (or a bare summary.json) is
read as is, without ``--extra``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from liggghts_drum import physics  # noqa: E402
from liggghts_drum.analysis.base import DrumGeometry, surface_axes  # noqa: E402
from liggghts_drum.analysis.steady import series_mean_error  # noqa: E402
from liggghts_drum.analysis.surface import THETA_DEFINITIONS, surface_end_angles  # noqa: E402
from liggghts_drum.frames import iter_frames  # noqa: E402


def summary_of(run: Path) -> dict | None:
    """The run's summary, analysing it first (shared pipeline) when the folder has dumps but none."""
    for cand in (run / "analysis" / "summary.json", run / "summary.json", run):
        if cand.is_file():
            return json.loads(cand.read_text())
    if (run / "scene.toml").is_file() and (run / "dumps").is_dir():
        from liggghts_drum.scene import load
        from liggghts_drum.workflow import analyze_run

        return analyze_run(load(run / "scene.toml"), run)
    return None


def row(run: Path, s: dict) -> dict:
    out = {"run": str(run), "steady": s.get("steady"), "n_frames": s.get("n_frames"), "regime": s.get("regime")}
    if not s.get("averaged"):
        out["note"] = s.get("note") or s.get("steady_detection", {}).get("reason")
        return out
    out["theta_default"] = (s["angle_of_repose_deg"], s["angle_of_repose_err_deg"])
    td = s.get("theta_definitions") or {}
    for k in THETA_DEFINITIONS:
        if f"{k}_deg" in td:
            out[f"theta_{k}"] = (td[f"{k}_deg"], td[f"{k}_err_deg"])
    fd = s.get("fill_level_definitions") or {}
    out["fill_surface"] = s.get("fill_level")
    out["eps_surface_deg"] = s.get("segment_half_angle_deg")
    for k in ("solids_volume_fraction", "passive_solid_fraction", "from_particle_volume"):
        if k in fd:
            out[k] = (fd[k], fd.get(f"{k}_err"))
    w = s.get("wall", {})
    out["wall_velocity_ratio"] = (w.get("velocity_ratio"), w.get("velocity_ratio_err"))
    out["wall_spin_over_omega"] = (w.get("spin_over_omega"), w.get("spin_over_omega_err"))
    rec = run / "run.json"
    if rec.is_file():
        r = json.loads(rec.read_text())
        out["cpu_s"] = r.get("cpu_s")
        out["particle_steps"] = r.get("particle_steps")
    return out


def extra_pass(run: Path, s: dict, *, n_cols: int = 24, n_blocks: int = 10) -> dict:
    """Wetted arc, mean surface profile, θ by thirds (see the module docstring)."""
    from liggghts_drum.scene import load
    from liggghts_drum.workflow import analysis_band_m

    scene = load(run / "scene.toml")
    geom = DrumGeometry(rpm=scene.drum.rpm, diameter_m=scene.drum.diameter_m, band_m=analysis_band_m(scene))
    theta = math.radians(s["angle_of_repose_deg"])
    t, n = surface_axes(theta)
    start = s["steady_from_step"]
    files = sorted(str(p) for p in (run / "dumps").glob("dump.*.txt*"))
    req, opt = geom.columns()
    R = geom.radius_m
    eps_wet, lo_all, hi_all, cdist = [], [], [], []
    u_edges = np.linspace(-R, R, n_cols + 1)
    height_sum = np.zeros(n_cols)
    height_cnt = np.zeros(n_cols)
    for fr in iter_frames(files, columns=req, optional=opt):
        if fr.step < start:
            continue
        p = geom.particles(fr)
        half = geom.band_half_length(fr)
        if math.isfinite(half):
            p = p.subset(np.abs(p.z) <= half, names=("x", "y", "z", "radius", "mass"))
        lo, hi = surface_end_angles(p)
        cdist.append(math.hypot(np.average(p.x, weights=p.mass), np.average(p.y, weights=p.mass)))
        eps_wet.append(0.5 * (hi - lo))
        lo_all.append(lo)
        hi_all.append(hi)
        u = p.x * t[0] + p.y * t[1]
        r = p.x * n[0] + p.y * n[1]
        d = 2.0 * float(np.mean(p.radius))
        zlen = float(np.ptp(p.z)) + d
        width = u_edges[1] - u_edges[0]
        m_top = max(1, int(round(0.9 * width * zlen / d**2)))
        col = np.digitize(u, u_edges) - 1
        for k in range(n_cols):
            rk = r[col == k]
            if len(rk) < max(3, m_top):
                continue
            top = np.partition(rk, m_top - 1)[:m_top]
            height_sum[k] += float(np.median(top))
            height_cnt[k] += 1
    eps_wet = np.asarray(eps_wet)
    e_m, e_e = series_mean_error(np.degrees(eps_wet), n_blocks)
    lo_m, lo_e = series_mean_error(np.degrees(lo_all), n_blocks)
    hi_m, hi_e = series_mean_error(np.degrees(hi_all), n_blocks)
    nf = len(eps_wet)
    c_m, c_e = series_mean_error(np.asarray(cdist), n_blocks)
    eps_c = segment_half_angle_from_centroid(c_m / R)
    uc = 0.5 * (u_edges[1:] + u_edges[:-1])
    # columns present in at least 90 % of the frames: the surface profile (r from the axis along n)
    ok = height_cnt >= 0.9 * nf
    prof = [(float(uc[k]), float(height_sum[k] / height_cnt[k])) for k in range(n_cols) if ok[k]]
    slopes = []
    if len(prof) >= 10:
        uu, hh = np.array(prof).T
        for part in np.array_split(np.arange(len(uu)), 5):
            b = np.polyfit(uu[part], hh[part], 1)[0]
            # the surface line r = a + b u is steeper than the mean θ by atan(b) (as in the fit)
            slopes.append((float(uu[part].mean()), s["angle_of_repose_deg"] + math.degrees(math.atan(b))))
    # θ (default definition) per third of the steady frames, from the summary's time series
    ts = run / "analysis" / "timeseries.csv"
    thirds = []
    if ts.is_file():
        a = np.genfromtxt(ts, delimiter=",", names=True)
        th = a["theta_deg"][a["step"] >= start]
        for part in np.array_split(th, 3):
            thirds.append(series_mean_error(part, max(2, n_blocks // 3)))
    return {
        "frames": nf,
        "eps_wet_deg": (e_m, e_e),
        "fill_from_eps_wet": physics.segment_fill_fraction(math.radians(e_m)),
        "centroid_distance_m": (c_m, c_e),
        "eps_centroid_deg": math.degrees(eps_c),
        "fill_from_eps_centroid": physics.segment_fill_fraction(eps_c),
        "psi_lo_deg": (lo_m, lo_e),
        "psi_hi_deg": (hi_m, hi_e),
        "surface_profile_u_r_m": prof,
        "local_theta_deg_by_fifth_of_chord": slopes,
        "theta_by_third_deg": thirds,
    }


def segment_half_angle_from_centroid(c_over_r: float) -> float:
    """ε of the circular segment whose centroid lies ``c_over_r`` radii from the centre:
    c/R = 4 sin³ε / (3 (2ε − sin 2ε)), decreasing in ε; bisection."""
    g = lambda e: 4.0 * math.sin(e) ** 3 / (3.0 * (2.0 * e - math.sin(2.0 * e)))  # noqa: E731
    lo, hi = 1e-3, math.pi - 1e-3
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) > c_over_r else (lo, mid)
    return 0.5 * (lo + hi)


def fmt(v, nd=2):
    if v is None:
        return "—"
    if isinstance(v, (tuple, list)):
        m, e = v
        if m is None:
            return "—"
        return f"{m:.{nd}f} ± {e:.{nd}f}" if e is not None and math.isfinite(e) else f"{m:.{nd}f}"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def random_gas(n: int, radius_m: float, length_m: float, d_max_m: float, rng, periodic: bool) -> np.ndarray:
    """``n`` non-overlapping sphere centres (diameter ``d_max_m``, 2 % margin) uniformly in the drum
    (random sequential addition; minimum image along a periodic z, end clearance otherwise)."""
    rmax = radius_m - 0.51 * d_max_m
    zh = 0.5 * length_m if periodic else 0.5 * length_m - 0.51 * d_max_m
    dmin2 = (1.02 * d_max_m) ** 2
    pts = np.empty((n, 3))
    k, tries = 0, 0
    while k < n:
        tries += 1
        if tries > 200 * n:
            raise RuntimeError(f"random sequential addition stuck at {k} of {n}")
        rr, ph = rmax * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        c = np.array([rr * math.cos(ph), rr * math.sin(ph), rng.uniform(-zh, zh)])
        dz = pts[:k, 2] - c[2]
        if periodic:
            dz -= length_m * np.round(dz / length_m)
        d2 = (pts[:k, 0] - c[0]) ** 2 + (pts[:k, 1] - c[1]) ** 2 + dz**2
        if k == 0 or d2.min() > dmin2:
            pts[k] = c
            k += 1
    return pts


def run_random_initial(scene_path: Path, out: Path) -> dict:
    import dataclasses

    from liggghts_drum import workflow
    from liggghts_drum.deck import initial as initial_mod
    from liggghts_drum.scene import load

    scene = load(scene_path)
    if scene.particles.shape != "sphere" or scene.lifters.enabled:
        raise SystemExit("--run-random-initial: spheres without lifters only")
    original = initial_mod.generate

    def generate(sc, derived=None):
        st = original(sc, derived)
        rng = np.random.default_rng(sc.run.seed + 1)
        d = derived or initial_mod.derive(sc)
        pos = random_gas(
            st.n_bodies, 0.5 * sc.drum.diameter_m, sc.drum.length_m, d.d_max_m, rng, sc.drum.end_caps == "periodic"
        )
        # fill from the bottom in the same order as the lattice (so nothing else changes)
        pos = pos[np.argsort(pos[:, 1], kind="stable")]
        return dataclasses.replace(st, centre_m=pos, sphere_pos_m=pos.copy())

    initial_mod.generate = generate
    return workflow.run_scene(scene, out, analyze=False, progress=False)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--run-random-initial"]:
        if len(argv) != 3:
            raise SystemExit("usage: theta_causes.py --run-random-initial SCENE.toml OUT_DIR")
        rec = run_random_initial(Path(argv[1]), Path(argv[2]))
        print({k: rec.get(k) for k in ("status", "cpu_s", "wall_s", "particle_steps")})
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--extra", action="store_true", help="second pass: wetted arc, surface profile, thirds")
    ap.add_argument("--json", type=Path, help="write all rows here")
    args = ap.parse_args(argv)
    rows = []
    for run in args.runs:
        s = summary_of(run)
        if s is None:
            print(f"{run}: no summary and no dumps", file=sys.stderr)
            continue
        r = row(run, s)
        if args.extra and s.get("averaged") and (run / "dumps").is_dir():
            r["extra"] = extra_pass(run, s)
        rows.append(r)
        print(f"## {run}")
        for k, v in r.items():
            if k == "extra":
                for kk, vv in v.items():
                    if kk == "surface_profile_u_r_m":
                        continue
                    print(f"  extra.{kk}: {vv}")
            else:
                print(f"  {k}: {fmt(v, 4 if 'fill' in k or 'fraction' in k or 'ratio' in k else 2)}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
