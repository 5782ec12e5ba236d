"""The sensitivity study of the ``pickup`` experiment: the modelling choices paper 1 leaves open, one at a time
and in combination, and which of them give the paper's cost ordering.
"""

from __future__ import annotations

import itertools
import json
from typing import Any

from nanoctl.config import apply_overrides, validate
from nanoctl.experiments.pickup.config import COST_UNITS, Config
from nanoctl.experiments.pickup.score import paper_ordering
from nanoctl.experiments.pickup.simulation import run_controllers

ONE_AT_A_TIME: dict[str, dict[str, Any]] = {
    "as configured": {},
    "no force noise": {"sim.noise_variance": 0.0},
    "silica substrate + silica ball pair (A_bs = 0.83e-20 J)": {"env.hamaker_bs": 0.83e-20},
    "humidity 90 %": {"env.humidity": 0.9},
    "v_max = 100 m/s^2": {"robust.v_max": 100.0, "adaptive.v_max": 100.0},
    "v_max = 1e4 m/s^2": {"robust.v_max": 1e4, "adaptive.v_max": 1e4},
    "critic NN input in units of 100 um": {"critic.input_scale": 1e-4},
    "critic learning rates 1e6": {"critic.action_rate": 1e6, "critic.critic_rate": 1e6},
    "HGO eps = 1e-5 s": {"hgo.eps1": 1e-5, "hgo.eps2": 1e-5},
    "HGO nominal model (4.1)-(4.2)": {"hgo.model": "consistent"},
    "paper gains for our adaptive NN (k_v = 5, Lambda = 1e-3)": {"adaptive.kv": 5.0, "adaptive.Lambda": 1e-3},
    "hard contact": {"plant.contact": "hard"},
}


def sensitivity(cfg: Config, seeds, progress) -> dict[str, Any]:
    """Factorial study over the unstated choices; reports which give Table 1's ordering PD > robust > NN."""
    rows = []
    combos = list(itertools.product(("penalty", "hard"), ("inverse_square", "printed", "model"),
                                    ("proof", "printed"), ("nominal", "with_v1"), (1e-7, 1e-6)))
    cache_pd: dict[tuple, dict] = {}
    with progress.bar(len(combos), "pickup sensitivity") as bar:
        for contact, form, sign, sat, nst in combos:
            c2 = cfg.model_copy(update={
                "plant": cfg.plant.model_copy(update={"contact": contact}),
                "robust": cfg.robust.model_copy(update={"fhat_form": form, "v1_sign": sign, "saturation_test": sat}),
                "sim": cfg.sim.model_copy(update={"noise_sample_time": nst})})
            key = (contact, nst)
            if key not in cache_pd:
                cache_pd[key], _ = run_controllers(c2, ["pd", "critic", "adaptive"], seeds)
            agg, _ = run_controllers(c2, ["robust"], seeds)
            res = {**cache_pd[key], **agg}
            row = {"contact": contact, "fhat_form": form, "v1_sign": sign, "saturation_test": sat,
                   "noise_sample_time": nst, "robust_captured": res["robust"]["captured_fraction"],
                   "robust_contact": res["robust"]["contact_time_s"]["mean"]}
            for u in COST_UNITS:
                cs = {k: res[k]["cost_all_units"][u]["mean"] for k in ("pd", "robust", "critic", "adaptive")}
                row[f"J_{u}"] = cs
                row[f"paper_order_{u}"] = paper_ordering(cs)
                row[f"order_with_ours_{u}"] = paper_ordering(cs, "adaptive")
            rows.append(row)
            bar.update(1)
    matching = [r for r in rows if any(r[f"paper_order_{u}"] for u in COST_UNITS)]
    oat = []
    with progress.bar(len(ONE_AT_A_TIME), "pickup one-at-a-time") as bar:
        for label, sets in ONE_AT_A_TIME.items():
            data = apply_overrides(cfg.model_dump(mode="json"), [f"{k}={json.dumps(v)}" for k, v in sets.items()])
            c2 = validate(Config, data)
            res, _ = run_controllers(c2, ["pd", "robust", "critic", "critic_hgo", "adaptive"], seeds)
            row = {"change": label, "overrides": sets,
                   "captured": {k: res[k]["captured_fraction"] for k in res},
                   "contact_time_s": {k: res[k]["contact_time_s"]["mean"] for k in res}}
            for u in COST_UNITS:
                cs = {k: res[k]["cost_all_units"][u]["mean"] for k in res}
                row[f"J_{u}"] = cs
                row[f"paper_order_{u}"] = paper_ordering(cs)
                row[f"order_with_ours_{u}"] = paper_ordering(cs, "adaptive")
            oat.append(row)
            bar.update(1)
    ours = {u: sum(bool(r[f"order_with_ours_{u}"]) for r in rows) for u in COST_UNITS}
    return {"one_at_a_time": oat, "rows": rows, "n_combinations": len(rows), "n_paper_ordering": len(matching),
            "n_ordering_with_ours_as_nn": ours,
            "paper_ordering_combinations": [{k: r[k] for k in ("contact", "fhat_form", "v1_sign", "saturation_test",
                                                                "noise_sample_time")}
                                            | {"units": [u for u in COST_UNITS if r[f"paper_order_{u}"]]}
                                            for r in matching]}
