"""Issue 11, claim F9.rolling_0.97: where round the drum the wall-contact particles fall behind the wall.

Not a timed benchmark: the helper behind the F9.rolling_0.97 explanation. The paper's Fig. 9 averages
the tangential velocity of every particle in contact with the cylinder wall; a bed in rigid rotation
would read 0.97 (centres at r ≈ 48.5 mm). This reads the steady end of finished run folders' dumps and
prints, per 10° of azimuth (0° = +x, the side the bed rises on for rpm > 0; the bottom is −90°), the
wall contacts per frame and their mean azimuthal velocity over the wall speed, by two contact rules:
the analysis' own (ρ + a ≥ R − 0.1 a, ``analysis.wall``) and a strict one (ρ + a ≥ R).

Usage::

    nice -n 10 .venv/bin/python benchmarks/wall_by_angle.py RUN_DIR... [--frames 120]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from liggghts_drum.analysis.wall import CONTACT_TOL, azimuthal_velocity, touches_wall  # noqa: E402
from liggghts_drum.frames import read_frames  # noqa: E402
from liggghts_drum.runfolder import RunFolder  # noqa: E402

BINS_DEG = np.arange(-180.0, 181.0, 10.0)
RULES = {f"analysis (rho + a >= R - {CONTACT_TOL:g} a)": CONTACT_TOL, "strict (rho + a >= R)": 0.0}


def by_angle(run_dir: Path, n_frames: int) -> dict:
    """Per rule: (contacts per frame, mean v_phi / omega R) per azimuth bin, and the whole mean."""
    scene = RunFolder(run_dir).saved_scene()
    R, omega = 0.5 * scene.drum.diameter_m, scene.drum.rpm * 2 * np.pi / 60
    files = sorted((run_dir / "dumps").glob("dump.*.txt"), key=lambda p: int(p.name.split(".")[1]))[-n_frames:]
    nb = len(BINS_DEG) - 1
    sums = {k: (np.zeros(nb), np.zeros(nb)) for k in RULES}
    for f in files:
        fr = read_frames(f)[0]
        x, y, vx, vy, a = (np.asarray(fr[c]) for c in ("x", "y", "vx", "vy", "radius"))
        rho = np.hypot(x, y)
        vphi = azimuthal_velocity(x, y, vx, vy, rho) / (omega * R)
        i_all = np.clip(np.digitize(np.degrees(np.arctan2(y, x)), BINS_DEG) - 1, 0, nb - 1)
        for k, tol in RULES.items():
            sel = touches_wall(rho, a, R, tol)
            s, n = sums[k]
            s += np.bincount(i_all[sel], vphi[sel], nb)
            n += np.bincount(i_all[sel], minlength=nb)
    out = {}
    for k, (s, n) in sums.items():
        with np.errstate(invalid="ignore", divide="ignore"):
            out[k] = {"per_frame": n / len(files), "ratio": s / n, "mean": s.sum() / n.sum()}
    return {"frames": len(files), "rules": out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--frames", type=int, default=120, help="the last N dumps (the steady end)")
    args = ap.parse_args(argv)
    for run in args.runs:
        res = by_angle(run, args.frames)
        print(f"\n### {RunFolder(run).saved_scene().name} ({run.name}, last {res['frames']} frames)\n")
        names = list(res["rules"])
        print("| azimuth (°) | " + " | ".join(f"{k}: contacts/frame, v/ωR" for k in names) + " |")
        print("|---|" + "---|" * len(names))
        for j in range(len(BINS_DEG) - 1):
            cells = [(res["rules"][k]["per_frame"][j], res["rules"][k]["ratio"][j]) for k in names]
            if all(c[0] < 0.5 for c in cells):
                continue
            print(
                f"| {BINS_DEG[j]:.0f} to {BINS_DEG[j + 1]:.0f} | "
                + " | ".join(f"{n:.1f}, {r:.3f}" for n, r in cells)
                + " |"
            )
        print(
            "| **all** | "
            + " | ".join(f"{res['rules'][k]['per_frame'].sum():.0f}, **{res['rules'][k]['mean']:.3f}**" for k in names)
            + " |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
