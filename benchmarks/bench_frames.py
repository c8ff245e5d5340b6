"""Throughput and peak memory of the dump reader and of the full analysis on a >= 1 GB dump.

Usage::

    python benchmarks/bench_frames.py [--path /tmp/bench_dump.txt] [--gb 1.05] [--keep]

Writes a synthetic LIGGGHTS-format dump (20,000 spheres per frame, the paper's 14 dump
columns, ``%g`` numbers as LIGGGHTS writes them; a Nakagawa-profile bed) of at least
``--gb`` GB, then runs each stage in a fresh subprocess so that its peak RSS
(``getrusage``) is its own:

* ``parse-all``: stream every frame, all columns;
* ``parse-analysis``: stream every frame, only the columns the analysis reads;
* ``parse-analysis-2proc``: the same with two parser processes (``workers=2``);
* ``analyze``: :func:`liggghts_drum.analysis.analyze` (two passes over the file), no plots;
* ``analyze-2proc``: the same with ``workers=2``.

Rows/s is trajectory rows divided by wall time (for ``analyze`` the file is read twice).
The dump is deleted afterwards unless ``--keep``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

N_PART = 20_000
RPM = 10.0


def generate(path: Path, gb: float) -> tuple[int, int]:
    """Write the dump; returns (frames, rows)."""
    import io

    import numpy as np

    from liggghts_drum.analysis.synthetic import nakagawa_fields, segment_bed
    from liggghts_drum.frames import write_dump

    rng = np.random.default_rng(0)
    om = RPM * 2 * math.pi / 60
    templates = []
    for _k in range(6):  # a few distinct frames, repeated with new step numbers
        b = segment_bed(N_PART, rng, length_m=0.15, theta_deg=27.0)
        b.update(nakagawa_fields(b, 27.0, 0.029, 0.302, om))
        b["vx"] = b["vx"] + rng.normal(0, 0.01, N_PART)
        n = N_PART
        cols = {
            "id": np.arange(1, n + 1),
            "type": np.ones(n, dtype=np.int64),
            "mol": np.zeros(n, dtype=np.int64),
            "x": b["x"],
            "y": b["y"],
            "z": b["z"],
            "vx": b["vx"],
            "vy": b["vy"],
            "vz": b["vz"],
            "omegax": rng.normal(0, 1, n),
            "omegay": rng.normal(0, 1, n),
            "omegaz": b["omegaz"] + rng.normal(0, 1, n),
            "radius": b["radius"],
            "mass": 2500 * 4 / 3 * math.pi * b["radius"] ** 3,
        }
        buf = io.BytesIO()
        write_dump(buf, 0, cols, [[-0.05, 0.05], [-0.05, 0.05], [-0.076, 0.076]])
        text = buf.getvalue()
        templates.append(text[text.index(b"ITEM: NUMBER") :])
    target = int(gb * 1e9)
    written = frames = 0
    with open(path, "wb") as fh:
        while written < target:
            chunk = b"ITEM: TIMESTEP\n%d\n" % (frames * 1000) + templates[frames % len(templates)]
            fh.write(chunk)
            written += len(chunk)
            frames += 1
    return frames, frames * N_PART


def stage(name: str, path: str) -> dict:
    """Run one stage in this process; returns timing and peak RSS."""
    import tempfile

    from liggghts_drum.analysis import analyze
    from liggghts_drum.analysis.base import DrumGeometry
    from liggghts_drum.frames import iter_frames

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # after imports
    t0 = time.perf_counter()
    c0 = time.process_time()
    rows = frames = 0
    extra = {}
    if name == "parse-all":
        for fr in iter_frames(path):
            rows += fr.natoms
            frames += 1
    elif name.startswith("parse-analysis"):
        workers = 2 if name.endswith("2proc") else None
        req, opt = DrumGeometry(rpm=RPM, diameter_m=0.1).columns()
        for fr in iter_frames(path, columns=req, optional=opt, workers=workers):
            rows += fr.natoms
            frames += 1
    elif name.startswith("analyze"):
        workers = 2 if name.endswith("2proc") else None
        with tempfile.TemporaryDirectory() as d:
            s = analyze(path, d, rpm=RPM, drum_diameter_m=0.1, plots=False, workers=workers)
        frames = s["n_frames_total"]
        rows = frames * N_PART
        extra = {
            "theta_deg": s["angle_of_repose_deg"],
            "r0_m": s["nakagawa"]["omega_fixed"]["r0_m"],
            "vm_mps": s["nakagawa"]["omega_fixed"]["vm_mps"],
        }
    dt = time.perf_counter() - t0
    cpu = time.process_time() - c0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # parser processes
    return {
        "stage": name,
        "frames": frames,
        "rows": rows,
        "seconds": dt,
        "rows_per_s": rows / dt,
        "rows_per_cpu_s": rows / cpu,
        "MB_per_s": os.path.getsize(path) / dt / 1e6,
        "peak_rss_MB": peak_mb,
        "rss_after_imports_MB": rss0,
        "child_peak_rss_MB": child_mb,
        **extra,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--path", default="/tmp/bench_dump.txt")
    ap.add_argument("--gb", type=float, default=1.05)
    ap.add_argument("--keep", action="store_true")
    ap.add_argument("--stage", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.stage:
        print(json.dumps(stage(a.stage, a.path)))
        return 0
    path = Path(a.path)
    if not (path.exists() and path.stat().st_size >= a.gb * 1e9):
        t = time.perf_counter()
        frames, rows = generate(path, a.gb)
        print(
            f"generated {path} ({path.stat().st_size / 1e9:.2f} GB, {frames} frames, "
            f"{rows:,} rows) in {time.perf_counter() - t:.0f} s"
        )
    print(f"file: {path.stat().st_size / 1e9:.2f} GB; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    results = []
    try:
        for name in ("parse-all", "parse-analysis", "parse-analysis-2proc", "analyze", "analyze-2proc"):
            out = subprocess.run(
                [sys.executable, __file__, "--stage", name, "--path", str(path)],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            r = json.loads(out.strip().splitlines()[-1])
            results.append(r)
            print(
                f"{name:21s} {r['rows_per_s'] / 1e6:5.2f} M rows/s ({r['rows_per_cpu_s'] / 1e6:5.2f} "
                f"per CPU-s of this process)  {r['MB_per_s']:5.0f} MB/s  "
                f"{r['seconds']:6.1f} s  peak RSS {r['peak_rss_MB']:4.0f} MB "
                f"({r['rss_after_imports_MB']:.0f} MB after imports"
                + (f", workers {r['child_peak_rss_MB']:.0f} MB each" if r["child_peak_rss_MB"] else "")
                + ")"
                + (
                    f"  (theta {r['theta_deg']:.2f} deg, r0 {r['r0_m'] * 1e3:.2f} mm, Vm {r['vm_mps']:.3f} m/s)"
                    if name.startswith("analyze")
                    else ""
                )
            )
    finally:
        if not a.keep:
            path.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
