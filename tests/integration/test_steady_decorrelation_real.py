"""The autocorrelation time of a real LIGGGHTS run is the flow's, not the sampling's.

One short run of the small drum dumped every 5 ms (0.2 revolutions after a 0.2 s settle, ~30 s);
its dumps analysed as they are and with every 2nd and 3rd frame. τ in frames must scale with the
sampling while τ in seconds stays put (measured: 0.17-0.18 s; 0.077 s from 1.5 revolutions: the
short series over-reads, on the safe side), and the summary's block count is
``floor(kept frames / 2τ)``.
"""

import math

import pytest

from liggghts_drum.analysis import analyze
from liggghts_drum.analysis.steady import BLOCK_TAUS, MIN_DECORRELATED_BLOCKS
from liggghts_drum.scene import derive, load
from liggghts_drum.workflow import run_scene

pytestmark = pytest.mark.liggghts


@pytest.fixture(scope="module")
def run(tmp_path_factory, request):
    scene = load(request.config.rootpath / "reference" / "third2010" / "scenes" / "small.toml").replace(
        **{"run.revolutions": 0.2, "run.settle_s": 0.2, "run.dump_interval_s": 0.005}
    )
    folder = tmp_path_factory.mktemp("steady") / "run"
    record = run_scene(scene, folder, progress=False)
    return scene, folder, record["analysis_summary"]


def test_summary_carries_the_decorrelation_of_the_steady_frames(run):
    scene, _, summary = run
    sd = summary["steady_detection"]
    assert summary["steady"] and summary["averaged"]
    n_kept = summary["n_frames"]
    assert sd["cut_frames"] + n_kept == summary["n_frames_total"]
    tau = sd["tau_frames"]
    assert 1.0 <= tau < n_kept and tau == max(sd["tau_frames_theta_deg"], sd["tau_frames_omega_bed_radps"])
    assert sd["decorrelated_blocks"] == math.floor(n_kept / (BLOCK_TAUS * tau))
    assert (
        summary["steady_decorrelated"] == sd["decorrelated"] == (sd["decorrelated_blocks"] >= MIN_DECORRELATED_BLOCKS)
    )
    d = derive(scene)
    assert sd["tau_steps"] == pytest.approx(tau * d.dump_every_steps)
    assert sd["tau_s"] == pytest.approx(tau * d.dump_every_steps * d.dt_s)
    # the bed's fluctuations forget within a fraction of a revolution (6 s), but not within a frame
    assert 2 * d.dump_every_steps * d.dt_s < sd["tau_s"] < 0.5


def test_tau_in_seconds_does_not_depend_on_the_dump_interval(run, tmp_path):
    scene, folder, summary = run
    dumps = sorted(str(p) for p in (folder / "dumps").glob("dump.*.txt"))
    dt_s = derive(scene).dt_s
    taus = {1: summary["steady_detection"]}
    for k in (2, 3):
        s = analyze(
            dumps[::k],
            tmp_path / f"every{k}",
            rpm=scene.drum.rpm,
            drum_diameter_m=scene.drum.diameter_m,
            band_m=None,
            dt_s=dt_s,
        )
        assert s["steady"]
        taus[k] = s["steady_detection"]
    for k in (2, 3):
        # τ in frames shrinks with the sampling, τ in seconds is the flow's
        assert taus[k]["tau_frames"] < taus[1]["tau_frames"] / (k * 0.6)
        assert taus[k]["tau_s"] == pytest.approx(taus[1]["tau_s"], rel=0.35)
