"""The regime from a scene's inputs alone (liggghts_drum/regime.py, slipmap/predict.py; issue 23).

Synthetic rows with a known rolling θ and a known threshold: the fit recovers them, the three
classes come in their order, a scene outside the fitted range is flagged, and the command line
prints the prediction of a real scene file or refuses a bad one in one line.
"""

import json
import math

import numpy as np
import pytest

from liggghts_drum.cli import main
from liggghts_drum.regime import (
    BULK,
    NO_SLIP,
    OUTSIDE,
    WALL_SLIP,
    Inputs,
    Predictor,
    ThetaModel,
    load_model,
    plan_note,
)
from liggghts_drum.slipmap import predict


def inputs(mu_p=0.7, mu_w=None, fill=0.3, froude=0.0056, d_over_dp=33.3, shape="sphere", lifters=False):
    return Inputs(mu_p, mu_p if mu_w is None else mu_w, fill, froude, d_over_dp, shape, 0.0, lifters)


def theta_of(i: Inputs) -> float:
    return 29.0 + 2.5 * math.log(i.mu_p)  # the synthetic beds' rolling θ


PHI_C, K = 105.0, 6.0


def synthetic_rows():
    """Beds that roll exactly when eps + theta + K ln(mu_w/0.7) >= PHI_C (theta the rolling one)."""
    rows = []
    for mu_p in (0.3, 0.5, 0.7, 1.0):
        for mu_w in (0.3, 0.5, 0.7, 1.0):
            for fill in np.linspace(0.15, 0.5, 8):
                i = inputs(mu_p, mu_w, float(fill))
                s = i.eps_deg + theta_of(i) + K * math.log(mu_w / 0.7)
                if abs(s - PHI_C) < 0.4:
                    continue  # keep a gap round the threshold, as real points have
                rolls = s >= PHI_C
                rows.append(
                    {
                        "name": f"p{len(rows)}",
                        "inputs": i,
                        "regime_class": NO_SLIP if rolls else WALL_SLIP,
                        # a slipping bed's measured theta is lower: the fit must not use it
                        "theta_deg": theta_of(i) if rolls else theta_of(i) - 8.0,
                    }
                )
    return rows


def test_theta_model_recovers_a_linear_law_and_its_loo_error_is_zero():
    pts = [(f"p{n}", inputs(mu, fill=f), theta_of(inputs(mu))) for n, (mu, f) in enumerate(
        [(0.3, 0.3), (0.5, 0.4), (0.7, 0.35), (1.0, 0.45), (0.4, 0.5), (0.9, 0.3)])]  # fmt: skip
    m = ThetaModel.fit(pts)
    assert "ln_mu_p" in m.features and m.sigma_deg < 1e-9
    assert m.predict(inputs(0.6)) == pytest.approx(theta_of(inputs(0.6)), abs=1e-9)


def test_the_fit_recovers_the_threshold_and_the_wall_term_from_rolling_theta_only():
    rows = synthetic_rows()
    p = predict.fit(rows)
    assert p.hits[0] == p.hits[1]  # every training point on its side
    assert p.gap_deg[0] <= PHI_C <= p.gap_deg[1] + 0.8  # the threshold sits in the data's gap
    assert 3.0 <= p.k_deg <= 10.0  # the wall term is found (K = 6 within the gap's reach)
    assert p.theta.sigma_deg < 1e-9  # theta fitted on the rolling beds only (the slipping ones read 8 deg low)


def test_three_classes_in_order_and_the_probability_falls_near_the_threshold():
    p = predict.fit(synthetic_rows())
    assert p.predict(inputs(0.7, 0.7, 0.45)).regime == NO_SLIP
    low = p.predict(inputs(0.7, 0.7, 0.15))
    assert low.regime == WALL_SLIP and low.probability > 0.99
    assert p.predict(inputs(0.7, 0.7, 0.15, lifters=True)).regime == NO_SLIP  # the declared rule
    # Mellmann's bulk slide with the predicted theta: below mu_w* the bed slides whatever else
    slide = p.predict(inputs(0.7, 0.3, 0.15))
    assert slide.mu_w_crit > 0.3 and slide.regime == BULK
    # a bed on the threshold is a coin toss, not a confident answer
    fill = next(f for f in np.linspace(0.2, 0.5, 3001) if p.score_deg(inputs(0.7, 0.7, float(f))) >= p.phi_c_deg)
    assert 0.3 < p.predict(inputs(0.7, 0.7, float(fill))).probability < 0.7


def test_outside_the_fitted_range_is_flagged_and_the_record_round_trips():
    p = predict.fit(synthetic_rows())
    far = p.predict(inputs(0.7, 0.7, 0.3, froude=0.2, shape="clump"))
    assert not far.trusted and far.line().startswith(OUTSIDE)
    assert any(o.startswith("froude") for o in far.outside) and any("clump" in o for o in far.outside)
    assert p.predict(inputs(0.7, 0.7, 0.3)).trusted
    again = Predictor.from_json(json.loads(json.dumps(p.to_json())))
    assert again.predict(inputs(0.5, 0.9, 0.33)) == p.predict(inputs(0.5, 0.9, 0.33))


def test_the_committed_predictor_answers_for_a_paper_scene(capsys):
    from liggghts_drum import data
    from liggghts_drum.scene import load

    scenes = data.paper_dir() / "scenes"
    assert main(["slipmap", "--predict", str(scenes / "f26_mu0.3.toml")]) == 0
    out = capsys.readouterr().out
    assert "predicted regime: wall-layer slip" in out  # the paper's slipping bed, from its inputs alone
    assert main(["slipmap", "--predict", str(scenes / "base.toml")]) == 0
    assert "predicted regime: no slip" in capsys.readouterr().out
    assert plan_note(load(scenes / "base_lifters.toml")).startswith("no slip")
    assert load_model().theta.sigma_deg < 1.0  # the step's error, measured (degrees)


def test_a_bad_scene_file_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[contact]\nmu_p = -1\n[particles]\nfill_level = 0.3\n")
    assert main(["slipmap", "--predict", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "mu_p" in err[0]
