"""End-to-end tests of the ``pushing`` experiment (paper 3) on the QUICK configuration."""

import functools
import json

import numpy as np
import pytest

from nanoctl.config import apply_overrides, validate
from nanoctl.experiments import pushing
from nanoctl.experiments.registry import Progress, resolve_config, run_experiment


def _quick(*extra):
    return resolve_config(pushing, quick=True, overrides=list(extra))


@pytest.fixture(scope="module")
def quick_summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("pushing")
    return run_experiment("pushing", out, quick=True, progress=Progress(quiet=True)), out / "pushing"


def test_quick_run_writes_summary_figures_and_fields(quick_summary):
    s, out = quick_summary
    assert s["status"] == "ok", s.get("message")
    on_disk = json.loads((out / "summary.json").read_text())
    for name in pushing.QUICK["cases"]:
        c = on_disk["cases"][name]
        for key in ("tracking_rmse_m", "convergence_time_s", "convergence_band_m", "force_error_rmse",
                    "contact_lost", "final_position_error_m"):
            assert key in c
        assert (out / f"{name}.png").exists() and (out / f"{name}.nc").exists()
    assert (out / "comparison.png").exists()
    assert len(s["claims"]) >= 4 and s["tables"][0]["rows"]


def test_quick_run_reproduces_the_qualitative_findings(quick_summary):
    s, _ = quick_summary
    c = s["cases"]
    # the NN tracks within the 1 nm band; the PD with the same gains lags by tens of nm (unmodelled friction)
    assert c["nn_rough"]["tracking_rmse_m"] < 1.5e-9
    assert c["pd_rough"]["tracking_rmse_m"] > 10 * c["nn_rough"]["tracking_rmse_m"]
    # 25.6 nm per axis of uncompensated drift: the tip meets the particle off-centre and loses it
    assert c["nn_drift_uncompensated"]["contact_lost"]
    assert c["nn_drift_uncompensated"]["final_position_error_m"] > 20e-9
    # with the true drift in s_d the push is as good as without drift
    assert c["nn_drift_truth"]["final_position_error_m"] < 1e-9


def test_halving_the_step_does_not_change_the_results():
    cfg = _quick()
    a = pushing.run_case(cfg, "nn_rough", dt=2e-5)["summary"]
    b = pushing.run_case(cfg, "nn_rough", dt=1e-5)["summary"]
    # the sampled controller changes with dt too; the metrics agree to a few percent
    assert b["tracking_rmse_m"] == pytest.approx(a["tracking_rmse_m"], rel=0.05)
    assert b["force_error_rmse"] == pytest.approx(a["force_error_rmse"], rel=0.2, abs=2e-12)
    assert b["final_position_error_m"] == pytest.approx(a["final_position_error_m"], abs=0.05e-9)
    assert b["contact_lost"] == a["contact_lost"]


def test_same_seed_same_run_other_seed_differs():
    cfg = _quick()
    a = pushing.run_case(cfg, "nn_drift_compensator", seed=3)
    b = pushing.run_case(cfg, "nn_drift_compensator", seed=3)
    c = pushing.run_case(cfg, "nn_drift_compensator", seed=4)
    np.testing.assert_array_equal(a["series"]["s"], b["series"]["s"])
    assert not np.array_equal(a["series"]["s"], c["series"]["s"])


def test_closed_loop_compiled_matches_pure():
    cfg = _quick("sim.push_length=2e-9", "sim.hold_s=0.0", "control.pre_s=0.0")
    name = "nn_rough"
    spec = pushing.case_spec(name)
    ref_run = pushing.run_case(cfg, name)
    # rerun the same loop with the pure-Python kernels on the same inputs
    orig = pushing.cases.closed_loop
    try:
        pushing.cases.closed_loop = functools.partial(orig, compiled=False)  # where run_case looks it up
        pure_run = pushing.run_case(cfg, name)
    finally:
        pushing.cases.closed_loop = orig
    assert spec["controller"] == "nn"
    np.testing.assert_allclose(pure_run["series"]["s"], ref_run["series"]["s"], rtol=1e-9, atol=1e-20)


def test_unknown_case_and_bad_config_are_errors():
    with pytest.raises(ValueError, match="unknown pushing case"):
        pushing.case_spec("nn_sideways")
    from nanoctl.errors import ConfigError

    with pytest.raises(ConfigError):
        validate(pushing.Config, apply_overrides(pushing.Config().model_dump(mode="json"), ["sim.dt=-1"]))
