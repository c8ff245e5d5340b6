"""``check`` on synthetic run folders: pass, fail, not run, no value; matching; exit status."""

import json
from pathlib import Path

import pytest

from liggghts_drum.check import VALUES, catalogue, check, command, load_claims
from liggghts_drum.errors import InputError
from liggghts_drum.io import write_json
from liggghts_drum.scene import derive, dumps_toml, load

SCENES = Path(__file__).resolve().parents[2] / "reference" / "third2010" / "scenes"


def summary(**over):
    s = {
        "angle_of_repose_deg": 27.4,
        "angle_of_repose_err_deg": 0.2,
        "r_s_m": 0.0075,
        "fill_level": 0.42,
        "segment_half_angle_deg": 81.0,
        "n_frames": 100,
        "steady": True,
        "regime": "rolling",
        "mellmann_mu_w_crit": 0.2,
        "band_used_m": 0.1,
        "inputs": {"rpm": 10.0, "half_width_m": 0.0025, "slice_m": 0.0005},
        "nakagawa": {
            "omega_fixed": {"r0_m": 0.029, "r0_err_m": 0.0005, "vm_mps": 0.30, "vm_err_mps": 0.005},
            "paper_procedure": {"r0_m": 0.029, "vm_mps": 0.30, "vm_err_mps": 0.005},
        },
        "wall": {
            "velocity_ratio": 0.95,
            "velocity_ratio_err": 0.005,
            "velocity_ratio_rigid": 0.97,
            "spin_ratio": 0.05,
            "spin_ratio_err": 0.002,
            "spin_over_omega": 1.2,
            "spin_over_omega_err": 0.05,
        },
    }
    for key, value in over.items():
        d = s
        parts = key.split("__")
        for p in parts[:-1]:
            d = d[p]
        d[parts[-1]] = value
    return s


def make_run(root, scene, status="ok", profile=None, spin_radps=1.0, **over):
    d = Path(root) / (scene.name + "_" + scene.digest())
    d.mkdir(parents=True)
    (d / "scene.toml").write_text(dumps_toml(scene))
    write_json(d / "run.json", {"status": status, "scene": scene.to_dict(), "derived": derive(scene).to_dict()})
    if status == "ok":
        write_json(d / "analysis" / "summary.json", summary(**over))
        if profile is not None:
            (d / "analysis" / "profile.csv").write_text(
                "r_m,v_t_mps,v_t_err_mps,spin_radps,spin_err_radps,count\n"
                + "".join(f"{r:.4f},{v:.5f},0.001,{spin_radps},0.1,20\n" for r, v in profile)
            )
    return d


def ref(scene_name, **replace):
    s = load(SCENES / f"{scene_name}.toml")
    return s.replace(**replace) if replace else s


def rows_by_id(rows):
    return {r.claim.id: r for r in rows}


def test_values_file_is_valid_and_every_claim_has_a_reason_and_source():
    claims = load_claims(VALUES, set(catalogue()))
    assert len(claims) >= 40
    for c in claims:
        assert c.reason and c.source and c.scenes
    ids = {c.id for c in claims}
    for must in (
        "F4.r0",
        "F4.V_m",
        "F3.r_s",
        "F10.theta",
        "M.epsilon",
        "M.theta",
        "M.mu_w_crit",
        "F9.rolling_0.97",
        "F5.slip_trend",
        "F5.core",
        "F7.lifters_remove_slip",
        "F12.roll",
        "F12.spin",
        "T2.N",
    ):
        assert must in ids


def test_no_results_is_refused_never_not_run(tmp_path, capsys):
    """A folder with no runs is bad input (issue 24 § 2): "53 not run" would read as a verdict."""
    with pytest.raises(InputError, match=f"no runs in {tmp_path}"):
        check(tmp_path)
    with pytest.raises(InputError):
        command(tmp_path)
    assert capsys.readouterr().out == ""


OMEGA = 10 * 3.141592653589793 / 30


def wall_layer(fraction_of_rigid: float) -> list[tuple[float, float]]:
    """A profile whose outermost layer (47.5-49.5 mm) moves at a fraction of rigid rotation (-Omega r)."""
    return [(r, -OMEGA * r * fraction_of_rigid) for r in (0.0475 + 0.0005 * i for i in range(5))]


def test_base_case_verdicts(tmp_path):
    make_run(tmp_path, ref("base"), profile=wall_layer(0.98))
    make_run(tmp_path, ref("base_lifters"), angle_of_repose_deg=27.0, wall__velocity_ratio=0.965)
    rows = rows_by_id(check(tmp_path))
    for cid in (
        "T2.d_p",
        "T2.N",
        "T2.Omega",
        "S2.dt",
        "S2.fill",
        "F3.r_s",
        "F4.V_m",
        "F10.theta",
        "F10.theta_lifters",
        "F10.same_theta",
        "F9.r_outer",
        "F9.rolling_0.97",
        "F3.slip",
        "S3.slab",
        "S3.band",
        "S4.lifters",
    ):
        assert rows[cid].verdict == "pass", (cid, rows[cid])
    assert rows["F5.fill"].verdict == "not run" and rows["F10.same_wall"].verdict == "pass"
    assert "± 0.0005" in rows["F4.r0"].ours
    # F4.r0 is information (the paper sets r0 by hand): its rule's verdict is reported, not counted
    assert rows["F4.r0"].verdict == "information" and "by its rule: pass" in rows["F4.r0"].note
    # Fig. 9's 0.97 is read on the Fig. 9 point (base) by the paper's measure, the A-B wall layer (0.98 of
    # rigid rotation here); the circumference average (0.95 of the wall speed) is reported beside it
    assert rows["F9.rolling_0.97"].claim.scenes == ("base",)
    assert rows["F9.rolling_0.97"].claim.quantity == "profile.wall_layer_velocity_ratio"
    assert rows["F9.rolling_0.97_circumference"].verdict == "information"


def test_failures_and_exit_status(tmp_path, capsys):
    make_run(tmp_path, ref("base"), nakagawa__omega_fixed__r0_m=0.040, angle_of_repose_deg=31.0)
    rows = rows_by_id(check(tmp_path))
    assert rows["F4.r0"].verdict == "information" and "by its rule: fail" in rows["F4.r0"].note
    assert rows["F10.theta"].verdict == "fail" and rows["T2.N"].verdict == "pass"
    assert command(tmp_path, show="fail") == 1
    out = capsys.readouterr().out
    assert "F10.theta" in out and "T2.N" not in out and "F4.r0" not in out
    assert "information (not counted): " in out


def test_every_claim_names_where_its_tolerance_comes_from():
    """Issue 22 §2: the paper's precision, a figure's reading, a physical argument, the analysis's own
    threshold, or an input; a claim whose tolerance is an analysis threshold says so."""
    from liggghts_drum.check import TOLERANCE_SOURCES, is_input_claim

    claims = load_claims(VALUES, set(catalogue()))
    for c in claims:
        category, _, how = c.tolerance_source.partition(":")
        assert category in TOLERANCE_SOURCES and how.strip(), c.id
        if category == "input":  # exact inputs; an input echo the paper rounds (F11.d_p) cites its precision
            assert is_input_claim(c), c.id
        if not is_input_claim(c):
            assert category != "input", c.id
        if "threshold" in c.reason and "analysis" in c.reason:  # e.g. the 2 Omega spin limit
            assert category == "analysis", c.id
    assert {c.id for c in claims if c.information} == {
        "F4.r0",
        "F9.rolling_0.97_circumference",
        "F11.sphere_fill_mu_slipping",
    }


def test_error_widens_the_tolerance(tmp_path):
    # 27.4 + 1.5 + 2 * 0.5 = 29.9 passes; with a 0.1 error it fails
    make_run(tmp_path / "a", ref("base"), angle_of_repose_deg=29.8, angle_of_repose_err_deg=0.5)
    make_run(tmp_path / "b", ref("base"), angle_of_repose_deg=29.8, angle_of_repose_err_deg=0.1)
    assert rows_by_id(check(tmp_path / "a"))["F10.theta"].verdict == "pass"
    assert rows_by_id(check(tmp_path / "b"))["F10.theta"].verdict == "fail"


def test_trend_compare_and_missing_scene(tmp_path):
    ratios = {"0.3": 0.40, "0.5": 0.55, "0.7": 0.70, "1.0": 0.85}
    for mu, vr in ratios.items():
        make_run(
            tmp_path,
            ref(f"f26_mu{mu}"),
            wall__velocity_ratio=vr,
            wall__spin_over_omega=6 - 4 * float(mu),
            profile=wall_layer(vr),
            spin_radps=7.0 - 4 * float(mu),
        )
    make_run(
        tmp_path,
        ref("f26_mu0.7_lifters"),
        wall__velocity_ratio=0.95,
        wall__spin_over_omega=1.2,
        profile=wall_layer(0.99),
        spin_radps=1.2,
    )
    rows = rows_by_id(check(tmp_path))
    assert rows["F5.slip_trend"].verdict == "pass"
    assert rows["F5.spin_trend"].verdict == "pass"
    assert rows["F7.lifters_remove_slip"].verdict == "pass"
    assert rows["F8.spin_no_lifters"].verdict == "pass"
    # Fig. 8 is read from the A-B spin profile in the outermost layer: 1.2 rad/s over pi/3 rad/s
    assert rows["F8.spin_lifters"].verdict == "pass" and rows["F8.spin_lifters"].ours.startswith("1.146")
    assert rows["F7.no_slip"].verdict == "not run"  # three of the four lifter scenes are missing
    assert "f26_mu0.3_lifters" in rows["F7.no_slip"].note
    assert rows["F11.spheres_slip"].verdict == "pass"


def test_reversed_trend_fails(tmp_path):
    for mu, vr in {"0.3": 0.85, "0.5": 0.70, "0.7": 0.55, "1.0": 0.40}.items():
        make_run(tmp_path, ref(f"f26_mu{mu}"), wall__velocity_ratio=vr, profile=wall_layer(vr))
    assert rows_by_id(check(tmp_path))["F5.slip_trend"].verdict == "fail"


def test_core_rotation_from_the_profile(tmp_path):
    omega = 10 * 3.141592653589793 / 30
    still = [(r / 1000, 0.001) for r in range(20, 50)]
    rigid = [(r / 1000, -omega * r / 1000) for r in range(20, 50)]
    make_run(tmp_path / "a", ref("f26_mu0.3"), profile=still, r_s_m=0.0195)
    make_run(tmp_path / "a", ref("f26_mu0.5"), profile=still, r_s_m=0.0195)
    make_run(tmp_path / "b", ref("f26_mu0.3"), profile=rigid, r_s_m=0.0195)
    make_run(tmp_path / "b", ref("f26_mu0.5"), profile=still, r_s_m=0.0195)
    assert rows_by_id(check(tmp_path / "a"))["F5.core"].verdict == "pass"
    assert rows_by_id(check(tmp_path / "b"))["F5.core"].verdict == "fail"


def test_matching_by_parameters_and_failed_runs(tmp_path):
    # Another name, run length, seed and engine: still the base case's physics.
    make_run(
        tmp_path, ref("base", **{"name": "my_base", "run.revolutions": 10.0, "run.seed": 7, "engine.name": "numpy"})
    )
    # A failed run of base_lifters counts as not run; other physics matches nothing.
    make_run(tmp_path, ref("base_lifters"), status="failed")
    make_run(tmp_path, ref("base", **{"name": "other", "contact.mu_p": 0.5}), angle_of_repose_deg=10.0)
    rows = rows_by_id(check(tmp_path))
    assert rows["F10.theta"].verdict == "pass"
    assert rows["F10.theta_lifters"].verdict == "not run"


def test_replicates_are_averaged(tmp_path):
    make_run(tmp_path / "x", ref("base", **{"run.seed": 1}), angle_of_repose_deg=26.0)
    make_run(tmp_path / "y", ref("base", **{"run.seed": 2}), angle_of_repose_deg=28.0)
    r = rows_by_id(check(tmp_path))["F10.theta"]
    assert r.verdict == "pass" and r.ours.startswith("27 ") and r.note == "2 run(s)"


def test_no_value_when_the_summary_lacks_the_quantity(tmp_path):
    d = make_run(tmp_path, ref("base"))
    s = json.loads((d / "analysis" / "summary.json").read_text())
    s["nakagawa"] = {}
    s["regime"] = "not steady"
    write_json(d / "analysis" / "summary.json", s)
    rows = rows_by_id(check(tmp_path))
    assert rows["F4.r0"].verdict == "no value"


def test_equals_and_spread(tmp_path):
    make_run(tmp_path, ref("clumps_mu0.7", **{"name": "clumps_muw0.3", "drum.mu_wall": 0.3}), regime="sliding")
    for mu, f in {"0.3": 0.27, "0.5": 0.28, "0.7": 0.285, "1.0": 0.30}.items():
        make_run(tmp_path, ref(f"clumps_mu{mu}"), fill_level=f)
    rows = rows_by_id(check(tmp_path))
    assert rows["F11.muw0.3"].verdict == "pass"
    assert rows["F11.fill_mu"].verdict == "pass" and rows["F11.fill"].verdict == "pass"
    assert rows["F11.d_p"].verdict == "pass"


@pytest.mark.parametrize(
    "body,key",
    [
        (
            '[[claim]]\nid = "a"\ntext = "t"\nsource = "s"\nreason = "r"\nscene = "base"\nquantity = "summary.x"\n'
            'kind = "value"\npaper = 1.0\n',
            "claim[0] (a).tol",
        ),
        (
            '[[claim]]\nid = "a"\ntext = "t"\nsource = "s"\nreason = "r"\nscene = "nope"\nquantity = "summary.x"\n'
            'kind = "max"\npaper = 1.0\n',
            "claim[0] (a).scene",
        ),
        (
            '[[claim]]\nid = "a"\ntext = "t"\nsource = "s"\nreason = "r"\nscene = "base"\nquantity = "summary.x"\n'
            'kind = "guess"\n',
            "claim[0] (a).kind",
        ),
    ],
)
def test_bad_claims_file_names_the_key(tmp_path, body, key):
    f = tmp_path / "v.toml"
    f.write_text(body)
    with pytest.raises(InputError) as exc:
        load_claims(f, set(catalogue()))
    assert exc.value.key == key


@pytest.mark.parametrize(
    "extra,key",
    [('tolerance_source = "guess: a hunch"\n', "tolerance_source"), ('role = "aside"\n', "role")],
)
def test_a_tolerance_source_and_role_are_from_their_lists(tmp_path, extra, key):
    f = tmp_path / "v.toml"
    f.write_text(
        '[[claim]]\nid = "a"\ntext = "t"\nsource = "s"\nreason = "r"\nscene = "base"\nquantity = "summary.x"\n'
        'kind = "max"\npaper = 1.0\n' + extra
    )
    with pytest.raises(InputError) as exc:
        load_claims(f, set(catalogue()))
    assert exc.value.key == f"claim[0] (a).{key}"
