"""The pendulum and two-link experiments end to end on their quick configurations."""

import json

import numpy as np
import pytest

from nanoctl.experiments.registry import resolve_config, run_experiment, load
from nanoctl.experiments.report import collect_deviations, write_report


@pytest.fixture(scope="module")
def pendulum_summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("res")
    s = run_experiment("pendulum", out, quick=True, seed=0, overrides=["trials=4"])
    return out, s


def test_pendulum_summary_fields(pendulum_summary):
    out, s = pendulum_summary
    assert s["status"] == "ok", s["message"]
    c = s["controllers"]
    assert set(c) >= {"state_feedback", "output_feedback", "state_feedback_tracking", "output_feedback_tracking",
                      "state_feedback_as_printed", "output_feedback_as_printed", "zero_control", "lqr", "optimum"}
    assert c["state_feedback"]["trials"] == 4 and c["state_feedback"]["successes"] == 4
    assert c["state_feedback_as_printed"]["successes"] == 0
    # the optimum is the yardstick: no closed loop beats it by more than the noise could explain
    assert c["state_feedback"]["cost_ratio_to_optimum"] > 1.0
    assert c["zero_control"]["cost_ratio_to_optimum"] > 3.0
    # zero control's discounted cost is below the working controller's: the discount hides quality
    assert c["zero_control"]["cost"] < c["state_feedback"]["cost"]
    assert all({"claim", "paper", "ours", "holds", "explanation"} <= set(k) for k in s["claims"])
    # the optimum of the charged cost, converged (its value is checked against IPOPT in tests/control)
    assert c["optimum"]["converged"] and c["optimum"]["cost_total"] == pytest.approx(58.6886, rel=1e-4)
    # the working design is near optimal for both feedback designs, and its critic matters
    assert c["state_feedback"]["cost_ratio_to_optimum"] < 1.15 and c["output_feedback"]["cost_ratio_to_optimum"] < 1.15
    ab = s["ablation"]
    assert ab["working"]["successes"] == 3  # QUICK: sweep_trials = 3
    assert ab["critic_off"]["cost_total"] >= 1.05 * ab["working"]["cost_total"]
    abt = s["ablation_tracking"]
    assert abt["mapping as printed (x2 = theta + T omega)"]["successes"] == 0
    assert abt["J-bar weight 1 (as printed)"]["cost_total"] > 3 * abt["working"]["cost_total"]
    assert set(s["timing"]["state_feedback"]) >= {"step_time_ms_mean", "step_time_ms_first_s"}
    on_disk = json.loads((out / "pendulum" / "summary.json").read_text())
    assert on_disk["seed"] == 0 and on_disk["config"]["trials"] == 4 and on_disk["version"]
    assert (out / "pendulum" / "fig3_state_feedback.png").stat().st_size > 10_000


def test_report_lists_claims_and_deviations(pendulum_summary, tmp_path):
    out, s = pendulum_summary
    md, html = write_report(out, [s])
    text = md.read_text()
    assert "Claims of the papers" in text and "100/100" in text and "Quick run" in text
    assert "residual gradient" in text.lower()
    assert html.read_text().startswith("<!doctype html>")
    devs = collect_deviations()
    assert any("adaptive_critic.py" in f for f, _, _ in devs) and len(devs) >= 5


def test_same_seed_same_summary(tmp_path):
    from nanoctl.experiments.pendulum import _run_controller

    cfg = resolve_config(load("pendulum"), quick=True, overrides=["trials=2"])
    a, _ = _run_controller("output_feedback", cfg, trials=2, seed=5, torque_bound=5.0)
    b, _ = _run_controller("output_feedback", cfg, trials=2, seed=5, torque_bound=5.0)
    c, _ = _run_controller("output_feedback", cfg, trials=2, seed=6, torque_bound=5.0)
    assert a == b
    assert a != c


def test_two_link_quick(tmp_path):
    s = run_experiment("two_link", tmp_path, quick=True, seed=0)
    assert s["status"] == "ok", s["message"]
    c = s["controllers"]
    # as printed (alpha_a = 1e-5) the arm falls and hangs far from zero; the working controller holds it
    assert c["state_feedback_as_printed"]["final_error_deg"] > 45
    assert c["state_feedback"]["final_error_deg"] < 2.0
    assert c["pd_gravity"]["final_error_deg"] < 0.5
    assert np.isfinite(c["optimum_free"]["cost_beyond_gravity"]) and c["optimum_free"]["converged"]
    # QUICK (1.5 s): our design settles near its 1 s goal; the band optimum converged and held the band
    assert c["optimum"]["converged"] and c["optimum"]["band"]["band_held"]
    assert c["optimum"]["band"]["settle_by_s"] == max(c["state_feedback"]["settling_time_s"],
                                                      c["output_feedback"]["settling_time_s"])
    for name in ("state_feedback", "output_feedback"):
        assert c[name]["settled"] == c[name]["trials"] and 1.0 < c[name]["settling_time_s"] < 1.3
        # near optimal, and not below the optimum (noise aside, no controller beats it)
        assert 0.98 < c[name]["cost_ratio_to_optimum"] < 1.5
    # the critic matters: without it the arm is not brought back and the optimum's objective is far higher
    ab = s["ablation"]
    assert ab["critic_off"]["settled"] == 0 and ab["critic_off"]["cost_band"] > 1.05 * ab["working"]["cost_band"]
    assert s["gain_conditions"]["state_feedback"]["applies"] is False


def test_threaded_trials_equal_sequential():
    from nanoctl.experiments.pendulum import _run_controller

    cfg1 = resolve_config(load("pendulum"), quick=True, overrides=["workers=1"])
    cfg2 = resolve_config(load("pendulum"), quick=True, overrides=["workers=2"])
    a, _ = _run_controller("state_feedback", cfg1, trials=4, seed=3, torque_bound=5.0)
    b, _ = _run_controller("state_feedback", cfg2, trials=4, seed=3, torque_bound=5.0)
    assert a == b
