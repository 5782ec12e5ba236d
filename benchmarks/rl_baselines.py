"""RL baselines (Stable-Baselines3 SAC and TD3) on the nanoctl Gymnasium environments, beside the papers' controllers.

Run by hand (not a test; needs ``pip install 'nanoctl[rl]'``)::

    PYTHONPATH=src python benchmarks/rl_baselines.py [--envs pendulum,two_link,pickup,pushing] [--scale 1.0]

For each environment: train SAC and TD3 for the stated step budget (seed 0, one torch thread), then
score the deterministic policy on the experiment's own trials (the same disturbance streams the
experiment draws for its seeds), with the experiment's cost: an episode's return is minus that cost
(tests/envs). Beside it, the experiment's controllers on the same trials: the adaptive critic, LQR/PD,
the iLQR optimum (paper 5), the paper-1 controllers (pick-up) and the paper-4 controllers (pushing).
Training rewards are scaled by a constant per environment (SB3 does not normalise rewards); the
learning curves and all scores are in the unscaled cost. Writes ``benchmarks/rl_baselines.json`` and
``docs/figures/rl_learning_curves.png``; ``docs/rl_baselines.md`` quotes them.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: env key -> gym id, make kwargs, training reward scale, step budget per algorithm
SETUPS = {
    "pendulum": dict(id="nanoctl/PendulumSwingUp-v0", kwargs={"quick": True}, reward_scale=1.0, steps=20_000),
    "two_link": dict(id="nanoctl/TwoLinkArm-v0", kwargs={"quick": True}, reward_scale=1e-2, steps=20_000),
    "pickup": dict(id="nanoctl/MicrospherePickup-v0", kwargs={"quick": True}, reward_scale=1e-4, steps=10_000),
    "pushing": dict(id="nanoctl/AFMPushing-v0", kwargs={"config": {"sim.push_length": 5e-8, "sim.pre_s": 0.0}},
                    reward_scale=1.0, steps=10_000),
}
ALGOS = ("SAC", "TD3")


# ------------------------------------------------------------------ the experiments' trials and baselines
def _paper5_trials(key, env):
    """(disturbance per trial, baseline rows) for the pendulum / two-link experiments (seed 0)."""
    from nanoctl.experiments._paper5 import trial_streams
    from nanoctl.experiments.registry import Progress, load, run_experiment
    from nanoctl.sim.noise import UniformNoise

    cfg = env.unwrapped.cfg
    n, dt = env.unwrapped.max_steps, cfg.dt
    if key == "pendulum":
        dists = [UniformNoise(bound=cfg.noise_bound).sample(d, n, 1, dt) for d, _ in trial_streams(0, cfg.trials)]
        names, col = ("state_feedback", "lqr", "zero_control", "optimum"), "cost_total"
    else:
        dists = [UniformNoise(bound=cfg.disturbance_bound).sample(d, n, 2, dt) for d, _ in trial_streams(0, cfg.trials)]
        names, col = ("state_feedback", "pd_gravity", "lqr", "optimum"), "cost_beyond_gravity"
    t0 = time.perf_counter()
    s = run_experiment(key, ROOT / "benchmarks" / "_rl_runs", quick=True, seed=0, progress=Progress(quiet=True))
    assert s["status"] == "ok", s["message"]
    rows = {nm: {"cost": s["controllers"][nm][col], "cost_std": s["controllers"][nm].get(f"{col}_std"),
                 "successes": s["controllers"][nm].get("successes", s["controllers"][nm].get("settled")),
                 "trials": s["controllers"][nm]["trials"]} for nm in names}
    del load
    return dists, rows, col, time.perf_counter() - t0


def _pickup_trials(env):
    from nanoctl.experiments import pickup as ex

    cfg = env.unwrapped.cfg
    seeds = list(range(cfg.sim.seeds))
    dists = [ex.draw_noise(cfg, np.random.default_rng(np.random.SeedSequence(sd).spawn(2)[1]), env.unwrapped.max_steps)
             for sd in seeds]
    rows = {}
    t0 = time.perf_counter()
    for nm in ("pd", "robust", "critic", "adaptive"):
        mets = [ex.simulate(cfg, nm, seed=sd)[1] for sd in seeds]
        c = [m["cost"] for m in mets if m["cost"] is not None]
        rows[nm] = {"cost": float(np.mean(c)) if c else None, "cost_std": float(np.std(c)) if c else None,
                    "successes": int(sum(m["captured"] for m in mets)), "trials": len(seeds)}
    return dists, rows, "cost (6.1)", time.perf_counter() - t0


def _pushing_trials(env):
    from nanoctl.experiments import pushing_rl as ex
    from nanoctl.sim.noise import UniformNoise

    u = env.unwrapped
    cfg = u.cfg
    seeds = [0, 1, 2]
    draws = []
    for sd in seeds:
        rng = ex.streams(sd)
        comp = ex.drift_compensator(cfg, rng["drift"])
        ref = ex.reference(cfg, u.params, u.substrate, u.t, comp.offset(u.t), comp.rate(u.t))
        dist = UniformNoise(bound=cfg.sim.disturbance_bound).sample(rng["disturbance"], u.max_steps, 3, cfg.sim.dt)
        draws.append((ref, dist))
    rows = {}
    t0 = time.perf_counter()
    for nm in ("online_rl", "traditional_nn"):
        sm = [ex.run_case(cfg, nm, seed=sd)["summary"] for sd in seeds]
        c = [m["cost"] for m in sm if m["cost"] is not None]
        rows[nm] = {"cost": float(np.mean(c)) if c else None, "cost_std": float(np.std(c)) if c else None,
                    "successes": int(sum(not m["contact_lost"] for m in sm)), "trials": len(seeds)}
    return draws, rows, "cost [nm^2 s]", time.perf_counter() - t0


def _evaluate(key, env, model, draws):
    """Deterministic policy on each trial: (costs, successes)."""
    u = env.unwrapped
    costs, succ = [], 0
    for d in draws:
        if key == "pushing":
            ref, dist = d
            obs, _ = u.reset(seed=0, options={"x0": np.r_[ref["pos"][0], 0.0, 0.0, 0.0]})
            u.ref, u.disturbance = ref, dist
            obs = u._obs()
        else:
            obs, _ = u.reset(seed=0)
            u.disturbance = d
        ret, done, infos = 0.0, False, []
        while not done:
            a, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = u.step(a)
            ret += r
            infos.append(info)
            done = term or trunc
        costs.append(-ret)
        last = infos[-1]
        if key == "pendulum":
            th = np.array([i["theta"] for i in infos])
            k = np.flatnonzero(np.abs(th) >= u.cfg.success_tol_rad)
            hold = int(round(u.cfg.hold_s / u.cfg.dt))
            succ += int(not last["diverged"] and (k.size == 0 or k[-1] + 1 <= len(th) - hold))
        elif key == "two_link":
            succ += int(last["settled"])
        elif key == "pickup":
            succ += int(last["events"]["captured"])
        else:
            succ += int(not last["events"]["contact_lost"])
    return costs, succ


def main() -> None:
    import gymnasium as gym
    import torch
    from gymnasium.wrappers import TransformReward
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.noise import NormalActionNoise

    import nanoctl  # noqa: F401  (registers the environments)

    ap = argparse.ArgumentParser()
    ap.add_argument("--envs", default=",".join(SETUPS))
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every step budget")
    ap.add_argument("--table", action="store_true", help="print the markdown table of the saved results and stop")
    args = ap.parse_args()
    if args.table:
        print(markdown_table(json.loads((ROOT / "benchmarks" / "rl_baselines.json").read_text())))
        return
    torch.set_num_threads(1)
    out_json = ROOT / "benchmarks" / "rl_baselines.json"
    results = json.loads(out_json.read_text()) if out_json.exists() else {}
    for key in args.envs.split(","):
        st = SETUPS[key]
        steps = int(st["steps"] * args.scale)
        env0 = gym.make(st["id"], **st["kwargs"])
        if key in ("pendulum", "two_link"):
            draws, rows, unit, t_base = _paper5_trials(key, env0)
        elif key == "pickup":
            draws, rows, unit, t_base = _pickup_trials(env0)
        else:
            draws, rows, unit, t_base = _pushing_trials(env0)
        res = {"id": st["id"], "kwargs": st["kwargs"], "episode_steps": env0.unwrapped.max_steps, "cost": unit,
               "trials": len(draws), "baselines": rows, "baseline_wall_s": t_base, "rl": {}}
        for algo in ALGOS:
            env = TransformReward(Monitor(gym.make(st["id"], **st["kwargs"])), lambda r, s=st["reward_scale"]: s * r)
            kw = dict(policy_kwargs={"net_arch": [64, 64]}, seed=0, verbose=0, learning_starts=1000)
            if algo == "SAC":
                model = SAC("MlpPolicy", env, **kw)
            else:
                n_act = env.action_space.shape[0]
                model = TD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(n_act), 0.1 * np.ones(n_act)),
                            **kw)
            t0 = time.perf_counter()
            model.learn(total_timesteps=steps)
            t_train = time.perf_counter() - t0
            mon = env.env  # the Monitor: raw episode returns
            curve = {"steps": np.cumsum(mon.get_episode_lengths()).tolist(),
                     "cost": [-r for r in mon.get_episode_rewards()]}
            t0 = time.perf_counter()
            costs, succ = _evaluate(key, env0, model, draws)
            res["rl"][algo] = {"steps": steps, "train_wall_s": t_train, "eval_wall_s": time.perf_counter() - t0,
                               "cost": float(np.mean(costs)), "cost_std": float(np.std(costs)), "costs": costs,
                               "successes": succ, "trials": len(draws), "curve": curve}
            print(f"{key} {algo}: {steps} steps in {t_train:.0f} s, cost {np.mean(costs):.6g} +- {np.std(costs):.3g}, "
                  f"successes {succ}/{len(draws)}", flush=True)
        results[key] = res
        out_json.write_text(json.dumps(results, indent=1))
    _figure(results)


def markdown_table(results) -> str:
    """The docs' table: per environment, RL rows (budget, wall time) and the papers' controllers."""
    lines = ["| environment | controller | training steps | train wall [s] | cost, mean +- std (trials) | successes |",
             "|---|---|---|---|---|---|"]
    for k in SETUPS:
        if k not in results:
            continue
        r = results[k]
        for algo, v in r["rl"].items():
            lines.append(f"| {k} | {algo} | {v['steps']} | {v['train_wall_s']:.0f} | "
                         f"{v['cost']:.5g} +- {v['cost_std']:.2g} ({v['trials']}) | {v['successes']}/{v['trials']} |")
        for nm, b in r["baselines"].items():
            c = "-" if b["cost"] is None else f"{b['cost']:.5g}" + ("" if b.get("cost_std") is None
                                                                    else f" +- {b['cost_std']:.2g}")
            sc = "-" if b.get("successes") is None else f"{b['successes']}/{b['trials']}"
            lines.append(f"| {k} | {nm} | - | - | {c} ({b['trials']}) | {sc} |")
    return "\n".join(lines)


def _figure(results) -> None:
    from nanoctl.experiments.plotting import new_figure, save_figure

    keys = [k for k in SETUPS if k in results]
    fig, ax = new_figure(len(keys), 1, height=2.2)
    for i, k in enumerate(keys):
        a = ax[i, 0]
        r = results[k]
        for algo, v in r["rl"].items():
            if v["curve"]["steps"]:
                a.plot(v["curve"]["steps"], v["curve"]["cost"], "o-", ms=2, label=f"{algo} (training episodes)")
        for j, (nm, b) in enumerate(r["baselines"].items()):
            if b["cost"] is not None:
                a.axhline(b["cost"], ls="--", lw=1, color=f"C{j + 2}", label=nm)
        a.set_yscale("log")
        a.set_ylabel(f"{k}: {r['cost']}", fontsize=7)
        a.legend(fontsize=6, ncol=2)
    ax[-1, 0].set_xlabel("training steps")
    ax[0, 0].set_title("Episode cost during training (lower is better) and the papers' controllers (dashed)")
    save_figure(fig, ROOT / "docs" / "figures" / "rl_learning_curves.png")


if __name__ == "__main__":
    main()
