"""Claims of the paper-5 experiments follow the numbers and settings of the run (constructed inputs)."""

import copy

from nanoctl.config import validate
from nanoctl.experiments import pendulum, two_link


def _row(successes=100, ratio=1.05, cost=5.0, diverged=0, trials=100):
    return {"trials": trials, "successes": successes, "diverged": diverged, "cost": cost,
            "cost_total": None if ratio is None else 58.7 * ratio, "cost_ratio_to_optimum": ratio}


def _cond(eq, name, value, lo, hi):
    return {"equation": eq, "condition": name, "value": value, "lower": lo, "upper": hi, "holds": lo < value < hi}


def _inputs(**over):
    rows = {"state_feedback": _row(), "output_feedback": _row(ratio=1.07), "state_feedback_tracking": _row(ratio=1.5),
            "output_feedback_tracking": _row(ratio=1.6), "state_feedback_as_printed": _row(0, None, None, 100),
            "output_feedback_as_printed": _row(0, None, None, 100), "lqr": _row(ratio=1.13),
            "zero_control": _row(0, 4.0, 2.0), "optimum": {**_row(None, 1.0, 4.2), "converged": True}}
    rows.update(over)
    t1 = [_cond("Eq. (34)", "l1", 0.1, -0.577, 0.577), _cond("Eq. (35)", "gamma", 0.5, 0.5, 1e9)]
    t2 = t1 + [_cond("Eq. (53)", "alpha_o |phi_o|^2", 4.0, 0.0, 1.0)]
    gains = {"state_feedback": {"applies": False, "reason": "outside the theorems"},
             "state_feedback_tracking": {"applies": True, "theorem1": t1, "theorem2": t2},
             "state_feedback_as_printed": {"applies": True, "theorem1": t1, "theorem2": t2}}
    ablation = {"working": {"successes": 20, "cost_total": 62.0}, "critic_off": {"successes": 0, "cost_total": 230.0}}
    abt = {"working": {"successes": 20, "cost_total": 83.0}, "no J-bar (critic unused)": {"successes": 20, "cost_total": 83.4}}
    observer = {"output_feedback": {"omega_error_rms_rad_s": 0.05, "omega_error_relative": 0.012},
                "output_feedback_tracking": {"omega_error_rms_rad_s": 0.07, "omega_error_relative": 0.02}}
    return rows, ablation, abt, gains, observer


def _by_start(claims, start):
    (c,) = [c for c in claims if c["claim"].startswith(start)]
    return c


def _pendulum_claim(start, inputs=None, cfg=None, **over):
    """The pendulum claim starting with ``start``, from ``inputs`` (or ``_inputs(**over)``) and ``cfg``."""
    rows, ab, abt, gains, obs = inputs if inputs is not None else _inputs(**over)
    return _by_start(pendulum._claims(cfg or pendulum.Config(), rows, ab, abt, gains, obs, None), start)


def test_near_optimal_judges_both_designs_and_follows_the_numbers():
    c = _pendulum_claim("The controller is near optimal")
    assert c["holds"] is True and "1.05" in c["ours"] and "1.07" in c["ours"]
    # output feedback over the threshold: the claim fails and says which design
    c = _pendulum_claim("The controller is near optimal", output_feedback=_row(ratio=1.54))
    assert c["holds"] is False and "Over the threshold: output feedback" in c["explanation"]
    # an unconverged optimum gives no ratio and no verdict
    c = _pendulum_claim("The controller is near optimal", state_feedback=_row(ratio=None),
                        output_feedback=_row(ratio=None))
    assert c["holds"] is None and "n/a" in c["ours"]


def test_discounted_cost_claim_is_computed():
    c = _pendulum_claim("The discounted cost (2)")
    assert c["holds"] is False and "52.4 % below" in c["ours"]  # 2.0 / 4.2 - 1 = -0.524
    c = _pendulum_claim("The discounted cost (2)", zero_control=_row(0, 4.0, 6.3))
    assert c["holds"] is True and "50 % above" in c["ours"]


def test_explanations_follow_the_settings_and_failures():
    rows, ab, abt, gains, obs = _inputs(output_feedback=_row(successes=97, diverged=1))
    cfg = validate(pendulum.Config, {"state_feedback": {**pendulum.WORKING, "lam": 0.6}, "trials": 100})
    claims = pendulum._claims(cfg, rows, ab, abt, gains, obs, None)
    assert "e = theta + 0.6 omega" in _by_start(claims, "State feedback succeeds in 100 of 100 trials: the previous")[
        "explanation"]
    of = _by_start(claims, "Output feedback succeeds in 100 of 100 trials: our working")
    assert of["holds"] is False and of["explanation"].startswith("3 failed: 1 diverged, 2 did not stay")
    sf = _by_start(claims, "State feedback succeeds in 100 of 100 trials: our working")
    assert sf["explanation"].startswith("no trial failed")
    t1 = _by_start(claims, "Theorem 1 conditions (32)-(35) hold")
    assert t1["holds"] is False and "Eq. (35): gamma = 0.5 not in (0.5, 1e+09)" in t1["explanation"]


def test_critic_claims_follow_the_ablation():
    cfg = pendulum.Config()
    rows, ab, abt, gains, obs = _inputs()
    claims = pendulum._claims(cfg, rows, ab, abt, gains, obs, None)
    assert _by_start(claims, "The critic NN improves the control")["holds"] is True
    assert _by_start(claims, "In paper 5's scheme the critic improves")["holds"] is False
    ab2 = copy.deepcopy(ab)
    ab2["critic_off"]["cost_total"] = 63.0  # +1.6 %: below the 5 % threshold
    c = _pendulum_claim("The critic NN improves the control", (rows, ab2, abt, gains, obs), cfg)
    assert c["holds"] is False and "+1.61 %" in c["ours"]


def test_observer_claim_uses_the_measured_error():
    inputs = _inputs()
    c = _pendulum_claim("The NN observer estimates", inputs)
    assert c["holds"] is True and "0.05 rad/s" in c["ours"]
    inputs[4]["output_feedback"]["omega_error_relative"] = 0.2
    assert _pendulum_claim("The NN observer estimates", inputs)["holds"] is False


def _arm_inputs():
    def r(settled=20, ratio=1.2, fe=0.03, ts=1.1):
        return {"trials": 20, "settled": settled, "final_error_deg": fe, "diverged": 0, "cost_ratio_to_optimum": ratio,
                "settling_time_s": ts if settled == 20 else None}

    rows = {"state_feedback": r(), "output_feedback": r(ratio=2.0), "state_feedback_tracking": r(ratio=46.0, ts=2.2),
            "output_feedback_tracking": r(ratio=46.3, ts=2.2), "state_feedback_as_printed": r(0, None, 81.0),
            "output_feedback_as_printed": r(0, None, 81.0), "pd_gravity": r(ratio=3.0), "lqr": r(0, 0.9, 9.9),
            "optimum": {"band": {"settle_by_s": 1.11, "weight": 2e7}, "converged": True},
            "optimum_free": {"final_error_deg": 11.7}}
    t1 = [_cond("Eq. (35)", "gamma", 0.5, 0.5, 1e9)]
    gains = {"state_feedback_as_printed": {"theorem1": t1}}
    ablation = {"working": {"trials": 20, "settled": 20, "cost_band": 1.6e5},
                "critic_off": {"trials": 20, "settled": 0, "cost_band": 3.4e9}}
    return rows, gains, ablation


def test_two_link_near_optimal_judges_both_designs():
    cfg = two_link.Config()
    rows, gains, ab = _arm_inputs()
    start = "Both designs reach the target with low cost (near optimal): our"
    c = _by_start(two_link._claims(cfg, rows, gains, ab), start)
    assert c["holds"] is False and "output feedback 2" in c["ours"]
    assert "Over the threshold: output feedback." in c["explanation"]
    rows["output_feedback"]["cost_ratio_to_optimum"] = 1.4
    c = _by_start(two_link._claims(cfg, rows, gains, ab), start)
    assert c["holds"] is True and "Over the threshold" not in c["explanation"] and "from 1.11 s" in c["ours"]
    rows["state_feedback"]["cost_ratio_to_optimum"] = None
    assert _by_start(two_link._claims(cfg, rows, gains, ab), start)["holds"] is None
    c = _by_start(two_link._claims(cfg, rows, gains, ab), "State feedback brings the arm back to zero (Fig. 6): the scheme")
    assert c["holds"] is False and "20 of 20 not within 0.2 deg" in c["explanation"]
    c = _by_start(two_link._claims(cfg, rows, gains, ab), "The scheme of paper 5 (previous working variant) is near")
    assert c["holds"] is False and "46" in c["ours"]


def test_two_link_claims_follow_the_settings_and_the_ablation():
    rows, gains, ab = _arm_inputs()
    cfg = validate(two_link.Config, {"model_learning": {"settle_time_s": 1.4, "input_gain_factor": 2.0}})
    claims = two_link._claims(cfg, rows, gains, ab)
    sf = _by_start(claims, "State feedback brings the arm back to zero (Fig. 6): our working")
    assert "holding the band from 1.4 s" in sf["explanation"] and "a factor 2 of the true" in sf["explanation"]
    assert "mean settling time 1.1 s" in sf["ours"]
    c = _by_start(claims, "The critic improves the control")
    assert c["holds"] is True and "0/20 settled" in c["ours"] and "weight 2e+07" in c["explanation"]
    obs = {"output_feedback": {"velocity_error_rms_rad_s": 3e-4, "velocity_error_relative": 0.0015},
           "output_feedback_tracking": {"velocity_error_rms_rad_s": 0.02, "velocity_error_relative": 0.1}}
    c = _by_start(two_link._claims(cfg, rows, gains, ab, obs), "The observer estimates the unmeasured states")
    assert c["holds"] is True and "0.15 % of the peak" in c["ours"] and "previous variant's NN observer 0.02" in c["ours"]
    obs["output_feedback"]["velocity_error_relative"] = 0.08
    c = _by_start(two_link._claims(cfg, rows, gains, ab, obs), "The observer estimates the unmeasured states")
    assert c["holds"] is False and "8 % of the peak" in c["ours"]
    ab["critic_off"]["cost_band"] = 1.62e5  # only 1.25 % dearer: below the 5 % threshold
    c = _by_start(two_link._claims(cfg, rows, gains, ab), "The critic improves the control")
    assert c["holds"] is False and "+1.25 %" in c["ours"]
