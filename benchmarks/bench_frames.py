"""Throughput and peak memory of the dump reader and of the full analysis, text against binary.

Usage::

    python benchmarks/bench_frames.py [--path /tmp/bench_dump.txt] [--gb 1.05] [--repeats 2] [--keep]
    python benchmarks/bench_frames.py --gb 0.25 --stages analyze-text-2pass,analyze-bin   # quick

Writes a synthetic LIGGGHTS-format dump (20,000 spheres per frame, the paper's 14 dump
columns, ``%g`` numbers as LIGGGHTS writes them; a Nakagawa-profile bed) of at least
``--gb`` GB, converts it with ``convert-dumps`` to the LIGGGHTS 3.8 binary layout (all
columns, and ``--columns analysis``; both binary format versions: 2, compressed, and 1, LIGGGHTS'
own layout), then runs each stage in a fresh subprocess so that its
peak RSS (``getrusage``) is its own, ``--repeats`` rounds with the stage order reversed every
other round (the machine is shared: ratios are taken within a round, then the median):

* ``parse-all``, ``parse-analysis``, ``parse-analysis-2proc``: text reader (all columns, the
  analysis columns, two parser processes);
* ``parse-bin``, ``parse-bin1``: the binary reader, analysis columns, format version 2 (compressed,
  what ``convert-dumps`` writes) and 1 (LIGGGHTS' layout);
* ``analyze-text-today``: today's path, the analysis of the commit before issue 15 (``--baseline``,
  extracted with ``git archive``): text, two passes;
* ``analyze-text-2pass``: text, two passes (``cache_mb=0``) with this commit's code;
* ``analyze-text``, ``analyze-bin``, ``analyze-bin-small``, ``analyze-bin1``: one pass, text /
  compressed binary / compressed binary with the analysis columns only / LIGGGHTS' binary layout;
  all give the same results (checked here too);
* ``analyze-bin-candidate``: ``analyze-bin`` with the package of ``--candidate DIR`` (a copy of
  ``liggghts_drum`` with a change to try, e.g. a patch applied), side by side with this checkout's.

Rows/s is trajectory rows divided by wall time of the stage; "per CPU-s" divides by the CPU
time of the stage's process from after its imports (start-up is not counted; the single-core
rate, less sensitive to the load). Ratios are to ``--ratio-to`` (default: today's path if run,
else ``analyze-text``). With ``--gb 0``, ``--path`` names an existing text dump (e.g. a real LIGGGHTS run's frames
concatenated; a 0.1 m drum at 10 rpm, as the synthetic bed), used and kept as it is, whatever its
atom count (every analysis runs with ``require_steady=False``: a short real run need not be
steady). The dumps made here are deleted afterwards unless ``--keep``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the "today" stage runs the code of an earlier commit, extracted to BENCH_CODE
sys.path.insert(0, os.environ.get("BENCH_CODE", str(ROOT)))
#: The commit before issue 15 (binary dumps, one pass): "today's text path".
BASELINE = "59149b5"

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

    natoms = next(iter(iter_frames(path, columns=["x"]))).natoms  # every frame of the bench's dumps
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # after imports
    t0 = time.perf_counter()
    c0 = time.process_time()
    rows = frames = 0
    extra = {}
    if name == "parse-all":
        for fr in iter_frames(path):
            rows += fr.natoms
            frames += 1
    elif name.startswith("parse-bin"):
        req, opt = DrumGeometry(rpm=RPM, diameter_m=0.1).columns()
        for fr in iter_frames(path, columns=req, optional=opt):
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
        kw = {} if name == "analyze-text-today" else {"cache_mb": 0 if name == "analyze-text-2pass" else 256}
        with tempfile.TemporaryDirectory() as d:
            s = analyze(path, d, rpm=RPM, drum_diameter_m=0.1, plots=False, workers=workers, require_steady=False, **kw)
            profile = (Path(d) / "profile.csv").read_text()
        frames = s["n_frames_total"]
        rows = frames * natoms
        extra = {
            "passes": s.get("passes", 2),
            "profile_digest": hashlib.sha256(profile.encode()).hexdigest()[:16],
            "wall_velocity_ratio": s["wall"]["velocity_ratio"],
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


STAGES = (
    "analyze-text-today",
    "parse-all",
    "parse-analysis",
    "parse-analysis-2proc",
    "parse-bin",
    "parse-bin1",
    "analyze-text-2pass",
    "analyze-text",
    "analyze-bin",
    "analyze-bin-small",
    "analyze-bin1",
    "analyze-bin-candidate",
)


def _input(name: str, paths: dict) -> Path:
    for form in ("bin-small", "bin1"):
        if name.endswith(form):
            return paths[form]
    return paths["bin"] if "bin" in name else paths["text"]


def _convert(text: Path, folder: Path, columns: str, to: str = "bin") -> Path:
    from liggghts_drum.convert import convert_dumps

    t = time.perf_counter()
    r = convert_dumps(text, folder, columns=columns, to=to, force=True)
    print(
        f"converted to {folder} ({to}, {columns} columns): {r['rows'] / (time.perf_counter() - t) / 1e6:.2f} M rows/s"
    )
    return folder / (text.name.rsplit(".", 1)[0] + ".bin")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--path", default="/tmp/bench_dump.txt")
    ap.add_argument("--gb", type=float, default=1.05)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--stages", default=",".join(STAGES), help="comma-separated subset of " + ", ".join(STAGES))
    ap.add_argument("--keep", action="store_true")
    ap.add_argument("--baseline", default=BASELINE, help=f"commit of today's path (default {BASELINE})")
    ap.add_argument("--candidate", help="folder holding a liggghts_drum package to bench as analyze-bin-candidate")
    ap.add_argument("--ratio-to", help="the stage ratios are taken to (default: analyze-text-today, else analyze-text)")
    ap.add_argument("--stage", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.stage:
        print(json.dumps(stage(a.stage, a.path)))
        return 0
    stages = [x for x in a.stages.split(",") if x and (a.candidate or not x.endswith("candidate"))]
    if a.candidate and "analyze-bin-candidate" not in stages:
        stages.append("analyze-bin-candidate")
    if a.candidate and not (Path(a.candidate) / "liggghts_drum").is_dir():
        ap.error(f"--candidate: {a.candidate!r} holds no liggghts_drum package")
    bad = [x for x in stages if x not in STAGES]
    if bad:
        ap.error(f"--stages: {bad} not among {', '.join(STAGES)}")
    path = Path(a.path)
    as_is = a.gb <= 0  # --gb 0: --path is an existing dump, used (and kept) as it is
    if as_is and not path.is_file():
        ap.error(f"--gb 0 needs an existing text dump at --path ({path})")
    if not as_is and not (path.exists() and path.stat().st_size >= a.gb * 1e9):
        t = time.perf_counter()
        frames, rows = generate(path, a.gb)
        print(
            f"generated {path} ({path.stat().st_size / 1e9:.2f} GB, {frames} frames, "
            f"{rows:,} rows) in {time.perf_counter() - t:.0f} s"
        )
    paths = {"text": path}
    if any("bin" in x for x in stages):
        paths["bin"] = _convert(path, path.parent / (path.stem + "_bin"), "all")
    if "analyze-bin-small" in stages:
        paths["bin-small"] = _convert(path, path.parent / (path.stem + "_bin_small"), "analysis")
    if any(x.endswith("bin1") for x in stages):
        paths["bin1"] = _convert(path, path.parent / (path.stem + "_bin1"), "all", to="liggghts-bin")
    nframes = sum(1 for _ in _frame_steps(paths["bin"])) if "bin" in paths else None
    print(f"file: {path.stat().st_size / 1e9:.2f} GB; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    for k, p in paths.items():
        per = f", {p.stat().st_size / nframes / 1e6:.3f} MB per frame" if nframes else ""
        print(f"  {k:9s} {p.stat().st_size / 1e9:.3f} GB ({p.stat().st_size / path.stat().st_size:.2f} of text{per})")
    rounds: list[dict] = []
    baseline = _baseline(a.baseline, path.parent) if "analyze-text-today" in stages else None
    try:
        for rep in range(a.repeats):
            order = stages if rep % 2 == 0 else stages[::-1]
            res = {}
            for name in order:
                code = baseline if name.endswith("today") else a.candidate if name.endswith("candidate") else None
                env = {**os.environ, "BENCH_CODE": str(code)} if code else None
                out = subprocess.run(
                    [sys.executable, __file__, "--stage", name, "--path", str(_input(name, paths))],
                    check=True,
                    capture_output=True,
                    text=True,
                    env=env,
                ).stdout
                r = json.loads(out.strip().splitlines()[-1])
                res[name] = r
                print(
                    f"[{rep + 1}] {name:21s} {r['rows_per_s'] / 1e6:5.2f} M rows/s ({r['rows_per_cpu_s'] / 1e6:5.2f} "
                    f"per CPU-s)  {r['seconds']:6.1f} s  peak RSS {r['peak_rss_MB']:4.0f} MB "
                    f"({r['rss_after_imports_MB']:.0f} MB after imports"
                    + (f", workers {r['child_peak_rss_MB']:.0f} MB each" if r["child_peak_rss_MB"] else "")
                    + ")"
                    + (
                        f"  passes {r['passes']}, theta {r['theta_deg']:.4f} deg, r0 {r['r0_m'] * 1e3:.3f} mm, "
                        f"profile {r['profile_digest']}"
                        if name.startswith("analyze")
                        else ""
                    ),
                    flush=True,
                )
            rounds.append(res)
    finally:
        if not a.keep:
            for k, p in paths.items():
                if k != "text" or not as_is:
                    p.unlink(missing_ok=True)
    _report(rounds, stages, a.ratio_to)
    return 0


def _baseline(rev: str, where: Path) -> Path:
    """The package as of commit ``rev``, extracted (read only) beside the dumps."""
    folder = where / f"bench_code_{rev}"
    if not (folder / "liggghts_drum").is_dir():
        folder.mkdir(parents=True, exist_ok=True)
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "liggghts_drum"], check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", str(folder)], input=tar.stdout, check=True)
    return folder


def _frame_steps(path: Path):
    from liggghts_drum.frames import iter_frames

    for fr in iter_frames(path, columns=["x"]):
        yield fr.step


def _report(rounds: list[dict], stages: list[str], ratio_to: str | None = None) -> None:
    """Ratios within each round, then the median over rounds; and whether the results agree."""
    import statistics

    prefer = ((ratio_to,) if ratio_to else ()) + ("analyze-text-today", "analyze-text", "analyze-text-2pass")
    base = next((b for b in prefer if b in stages), stages[0])
    print(f"\nmedian over {len(rounds)} round(s); ratio = rows/s of the stage / rows/s of {base} in the same round")
    for name in stages:
        wall = statistics.median(r[name]["rows_per_s"] for r in rounds)
        cpu = statistics.median(r[name]["rows_per_cpu_s"] for r in rounds)
        ratio = statistics.median(r[name]["rows_per_s"] / r[base]["rows_per_s"] for r in rounds)
        ratio_cpu = statistics.median(r[name]["rows_per_cpu_s"] / r[base]["rows_per_cpu_s"] for r in rounds)
        peak = max(r[name]["peak_rss_MB"] for r in rounds)
        print(
            f"{name:21s} {wall / 1e6:5.2f} M rows/s wall, {cpu / 1e6:5.2f} per CPU-s; "
            f"x{ratio:5.2f} wall, x{ratio_cpu:5.2f} CPU; peak RSS {peak:.0f} MB"
        )
    keys = ("theta_deg", "r0_m", "vm_mps", "wall_velocity_ratio", "profile_digest")
    got = {name: tuple(rounds[0][name][k] for k in keys) for name in stages if name.startswith("analyze")}
    if got:
        same = len(set(got.values())) == 1
        print("analysis results " + ("identical in every analyze stage" if same else f"DIFFER: {got}"))


if __name__ == "__main__":
    raise SystemExit(main())
