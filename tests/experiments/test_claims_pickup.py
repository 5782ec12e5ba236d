"""Paper 1's oscillation, observer and noise claims follow the numbers (constructed inputs)."""

from nanoctl.experiments import pickup


def _agg(tv, peak, cost, captured=1.0):
    return {"force_tv_after_contact_N": {"mean": tv}, "peak_force_N": {"mean": peak}, "cost": {"mean": cost},
            "captured_fraction": captured}


def _claims(per, sens=None):
    out = []
    pickup._oscillation_and_noise_claims(pickup.Config(), per, sens, out)
    return {c["claim"].split(" (")[0]: c for c in out}


def test_oscillation_index_and_hgo_follow_the_numbers():
    per = {"pd": _agg(10.0, 1.0, 500.0), "robust": _agg(1.2, 1.0, 230.0), "critic": _agg(5.0, 1.0, 170.0),
           "critic_hgo": _agg(1.0, 1.0, 200.0)}
    c = _claims(per)
    rob = c["The robust controller applies the force without large oscillation"]
    assert rob["holds"] is True and "here 0.6" in rob["explanation"]  # 1.2 / (2 x 1.0)
    nn = c["The NN controller avoids oscillation of the applied force"]
    assert nn["holds"] is False and "here 2.5" in nn["explanation"]  # 5 / 2 > 2
    hgo = [v for k, v in c.items() if k.startswith("With the high-gain observer")][0]
    assert hgo["holds"] is True and "J ratio 1.18" in hgo["explanation"]  # 200 / 170
    per["critic_hgo"] = _agg(1.0, 1.0, 300.0)  # 1.76 x > 1.5
    hgo = [v for k, v in _claims(per).items() if k.startswith("With the high-gain observer")][0]
    assert hgo["holds"] is False


def test_noise_tolerance_compares_the_cost_increase():
    per = {"robust": _agg(1.0, 1.0, 230.0), "critic": _agg(1.0, 1.0, 170.0)}
    u = pickup.Config().cost.units
    sens = {"one_at_a_time": [{"change": "as configured", f"J_{u}": {"robust": 230.0, "critic": 170.0}},
                              {"change": "no force noise", f"J_{u}": {"robust": 200.0, "critic": 160.0}}]}
    c = _claims(per, sens)["The NN controller tolerates the force noise better than the robust one"]
    assert c["holds"] is True and "NN +6.25 %, robust +15 %" in c["explanation"]
