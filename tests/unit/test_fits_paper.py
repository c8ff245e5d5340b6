"""The paper's own Fig. 4 procedure: r0 = 29 mm and Omega_hat fixed, V_m by least squares."""

import math
from pathlib import Path

import numpy as np
import pytest

from liggghts_drum.analysis.fits import fit_nakagawa_paper, nakagawa, paper_procedure_from_profile
from liggghts_drum.check import Result, quantity
from liggghts_drum.scene import load

OM = math.pi / 3  # 10 rpm
R0, VM = 0.029, 0.30
R_M = (np.arange(100) + 0.5) * 0.5e-3  # 0.5 mm slice centres, 0.25 .. 49.75 mm
SIGMA = 0.004 * (1 + R_M / 0.05)  # known, r-dependent per-slice errors
SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"


def noisy(rng, sigma=SIGMA):
    return nakagawa(R_M, R0, VM, OM) + rng.normal(0.0, 1.0, R_M.size) * sigma


def test_exact_data_and_range():
    f = fit_nakagawa_paper(R_M, nakagawa(R_M, R0, VM, OM), SIGMA, omega_radps=OM)
    assert f["ok"] and f["vm_mps"] == pytest.approx(VM, rel=1e-12)
    assert f["vm_weighted_mps"] == pytest.approx(VM, rel=1e-12)
    assert f["r0_m"] == 0.029 and f["r_range_m"] == [0.0075, 0.029]
    assert f["omega_hat_radps"] == OM
    assert f["n_points"] == int(np.sum((R_M >= 0.0075) & (R_M <= 0.029)))  # centres 7.75..28.75 mm
    assert "unweighted" in f["procedure"]


def test_vm_within_3_sigma_and_error_matches_scatter():
    rng = np.random.default_rng(7)
    one = fit_nakagawa_paper(R_M, noisy(rng), SIGMA, omega_radps=OM)
    assert abs(one["vm_mps"] - VM) < 3 * one["vm_err_mps"]
    assert abs(one["vm_weighted_mps"] - VM) < 3 * one["vm_weighted_err_mps"]
    fits = [fit_nakagawa_paper(R_M, noisy(rng), SIGMA, omega_radps=OM) for _ in range(2000)]
    vm = np.array([f["vm_mps"] for f in fits])
    vmw = np.array([f["vm_weighted_mps"] for f in fits])
    # the propagated errors do not depend on the noise: one number each
    assert np.std(vm, ddof=1) == pytest.approx(one["vm_err_mps"], rel=0.2)
    assert np.std(vmw, ddof=1) == pytest.approx(one["vm_weighted_err_mps"], rel=0.2)
    assert abs(vm.mean() - VM) < 4 * one["vm_err_mps"] / math.sqrt(len(vm))  # unbiased


def test_points_outside_the_range_have_no_influence():
    rng = np.random.default_rng(3)
    v = noisy(rng)
    base = fit_nakagawa_paper(R_M, v, SIGMA, omega_radps=OM)
    outside = (R_M < 0.0075) | (R_M > 0.029)
    v2, e2 = v.copy(), SIGMA.copy()
    v2[outside] = rng.normal(0, 50.0, outside.sum())
    e2[outside] = rng.uniform(1e-6, 10.0, outside.sum())
    bad = fit_nakagawa_paper(R_M, v2, e2, omega_radps=OM)
    for k in ("vm_mps", "vm_err_mps", "vm_weighted_mps", "vm_weighted_err_mps", "n_points"):
        assert bad[k] == base[k], k
    # NaN slices (empty) are ignored too
    v2[outside] = np.nan
    assert fit_nakagawa_paper(R_M, v2, e2, omega_radps=OM)["vm_mps"] == base["vm_mps"]


def test_too_few_points_and_missing_errors():
    f = fit_nakagawa_paper(R_M[:10], nakagawa(R_M[:10], R0, VM, OM), omega_radps=OM)
    assert not f["ok"] and math.isnan(f["vm_mps"])
    g = fit_nakagawa_paper(R_M, nakagawa(R_M, R0, VM, OM), None, omega_radps=OM)
    assert g["ok"] and g["vm_mps"] == pytest.approx(VM) and math.isnan(g["vm_err_mps"])


def test_from_profile_csv_is_the_same_rule(tmp_path):
    rng = np.random.default_rng(11)
    v = noisy(rng)
    p = tmp_path / "profile.csv"
    lines = ["r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count"]
    lines += [f"{r:.9g},{x:.9g},{e:.9g},1.0,,10" for r, x, e in zip(R_M, v, SIGMA)]
    p.write_text("\n".join(lines) + "\n")
    a = paper_procedure_from_profile(p, rpm=-10.0)  # the sense does not matter
    b = fit_nakagawa_paper(R_M, v, SIGMA, omega_radps=OM)
    assert a["vm_mps"] == pytest.approx(b["vm_mps"], rel=1e-7)
    assert a["vm_err_mps"] == pytest.approx(b["vm_err_mps"], rel=1e-6)
    assert a["n_points"] == b["n_points"] and a["source"] == str(p)


def test_check_finds_the_propagated_error():
    summary = {"nakagawa": {"paper_procedure": {"vm_mps": 0.29, "vm_err_mps": 0.0004}}}
    r = Result(Path("."), load(SCENES / "base.toml"), {}, summary)
    assert quantity(r, "summary.nakagawa.paper_procedure.vm_mps") == (0.29, 0.0004)
