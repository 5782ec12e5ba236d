"""The simulated AFM's ground truth, and the `drift` experiment end to end on its QUICK configuration."""

import json

import numpy as np
import pytest

from nanoctl.drift.simulate import DriftModel, drift_path, make_sample, scan


@pytest.mark.parametrize("kind", ["texture", "particles", "lattice", "steps"])
def test_scan_ground_truth_is_exact(kind):
    # an integer drift (3, -5) px must equal the undrifted scan moved by 3 rows down and 5 columns left
    rng = np.random.default_rng(0)
    s = make_sample(rng, kind, shape=(64, 80), margin=16)
    a = scan(s, (0.0, 0.0))
    b = scan(s, (3.0, -5.0))
    np.testing.assert_allclose(b[3:, :-5], a[:-3, 5:], rtol=0, atol=1e-12 * np.abs(a).max())


def test_drift_models():
    rng = np.random.default_rng(1)
    t = 256.0 * np.arange(5)
    xy, z, temp = drift_path(DriftModel(velocity=(0.1e-9, -0.2e-9)), t, rng)
    np.testing.assert_allclose(xy[-1], [0.1e-9 * 1024, -0.2e-9 * 1024])  # constant velocity, by hand
    np.testing.assert_allclose(z[-1], 0.005e-9 * 1024)  # 0.005 nm/s, Sec. II, paper 2
    # temperature follows x drift through alpha = 50 nm/K (plus 2 mK sensor noise)
    np.testing.assert_allclose(temp - 295.0, xy[:, 1] / 50e-9, atol=0.01)
    a, _, _ = drift_path(DriftModel(kind="random_walk"), t, np.random.default_rng(2))
    b, _, _ = drift_path(DriftModel(kind="random_walk"), t, np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)  # same seed, same path


@pytest.mark.slow
def test_experiment_quick(tmp_path):
    from nanoctl.experiments.registry import Progress, run_experiment

    s = run_experiment("drift", tmp_path, quick=True, seed=0, progress=Progress(quiet=True))
    assert s["status"] == "ok", s["message"]
    for sc in ("none", "pushed", "rewritten", "lattice", "large_jump"):
        for m in ("ours", "paper", "skimage", "opencv"):
            e = s["estimation"][sc][m]
            assert {"mean_error_px", "max_error_px", "final_error_px"} <= set(e)
        assert s["estimation"][sc]["ours"]["final_error_px"] < 1.0
    for m in ("nn", "kalman_cv", "last_value", "constant_velocity"):
        assert s["prediction"][m]["mean_error_nm"] > 0
    assert s["prediction"]["paper"] == {"mean_error_nm": 1.62, "peak_error_nm": 6.88}
    assert len(s["claims"]) >= 4
    for f in s["figures"]:
        assert (tmp_path / "drift" / f["file"]).is_file()
    # issue 12: no nan cell in the estimation table ("-" where there is no number or no timing)
    est_rows = s["tables"][0]["rows"]
    assert not [r for r in est_rows for x in r if isinstance(x, float) and not np.isfinite(x)]
    assert any(r[1] == "ours_height" and r[-1] == "-" for r in est_rows)
    json.loads((tmp_path / "drift" / "summary.json").read_text())


def test_drift_experiment_finds_the_real_data_beside_the_repository(monkeypatch):
    # the experiment's default folder is <repo>/../shared/data/afm (the module sits four folders below the repo)
    from pathlib import Path

    from nanoctl.experiments.drift.config import RealCfg
    from nanoctl.experiments.drift.real import _data_dir

    monkeypatch.delenv("NANOCTL_AFM_DATA", raising=False)
    repo = Path(__file__).resolve().parents[2]
    assert _data_dir(RealCfg()) == repo.parent / "shared" / "data" / "afm"
    assert _data_dir(RealCfg(data_dir="/x/y")) == Path("/x/y")
