"""The Gymnasium environments: API conformance (gymnasium's own checker), rendering, seeding, vector
environments, and the return of an episode against the experiment's own cost for the same controller and noise."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env

import nanoctl  # noqa: F401  (registers the ids)
from nanoctl.envs import ENV_IDS
from nanoctl.errors import ConfigError

IDS = sorted(ENV_IDS)
NAMES = [i.split("/")[1] for i in IDS]


@pytest.mark.parametrize("env_id", IDS, ids=NAMES)
@pytest.mark.parametrize("render_mode", [None, "rgb_array"], ids=["no_render", "rgb_array"])
def test_gymnasium_checker_passes_with_warnings_as_errors(env_id, render_mode):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, render_mode=render_mode)
        check_env(env.unwrapped)
    assert env.action_space.dtype == np.float32 and env.observation_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)


@pytest.mark.parametrize("env_id", IDS, ids=NAMES)
def test_render_returns_an_rgb_image(env_id):
    env = gym.make(env_id, render_mode="rgb_array", quick=True)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.shape[0] >= 64
    assert img.std() > 0  # something is drawn
    assert gym.make(env_id, quick=True).unwrapped.render() is None


def _rollout(env, seed, n=20):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(123)
    for _ in range(n):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        out.append(obs)
    return np.array(out), env.unwrapped.disturbance.copy()


@pytest.mark.parametrize("env_id", IDS, ids=NAMES)
def test_same_seed_same_observations(env_id):
    env = gym.make(env_id, quick=True)
    (a, da), (b, db), (_, dc) = _rollout(env, 4), _rollout(env, 4), _rollout(env, 5)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(da, db)
    assert not np.array_equal(da, dc)  # another seed, another disturbance


@pytest.mark.parametrize("env_id", IDS, ids=NAMES)
def test_make_vec_steps(env_id):
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", quick=True)
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2,) + envs.single_observation_space.shape
    obs, rew, term, trunc, _ = envs.step(np.zeros((2,) + envs.single_action_space.shape, dtype=np.float32))
    assert rew.shape == (2,) and np.all(np.isfinite(rew))
    envs.close()


def test_pendulum_observation_is_continuous_at_the_start():
    env = gym.make("nanoctl/PendulumSwingUp-v0")
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs, [-1.0, 0.0, 0.0], atol=1e-7)  # cos(pi), sin(pi), omega: no wrap jump
    obs2, _ = env.reset(seed=0, options={"x0": [np.pi + 1e-9, 0.0]})
    np.testing.assert_allclose(obs2, obs, atol=1e-6)
    assert info["theta"] == pytest.approx(-np.pi)


def test_bad_configuration_and_options_are_config_errors():
    with pytest.raises(ConfigError, match="unknown configuration key 'nope'"):
        gym.make("nanoctl/PendulumSwingUp-v0", config={"nope": 1})
    with pytest.raises(ConfigError, match="torque_bound"):
        gym.make("nanoctl/PendulumSwingUp-v0", config={"torque_bound": 0.0})
    with pytest.raises(ConfigError, match="x0"):
        gym.make("nanoctl/TwoLinkArm-v0").reset(options={"x0": [0.0]})
    from nanoctl.envs.two_link import TwoLinkArmEnv

    with pytest.raises(ConfigError, match="render_mode"):
        TwoLinkArmEnv(render_mode="human")


def _replay(env, actions):
    ret, infos = 0.0, []
    for a in actions:
        _, r, term, trunc, info = env.step(a)
        ret += r
        infos.append(info)
    assert trunc and not term
    return ret, infos


def test_pendulum_return_is_minus_the_experiments_cost_total_for_lqr():
    """The experiment's own saturated LQR trial (its noise stream) replayed in the env: same states, same cost."""
    from nanoctl.experiments import pendulum as ex
    from nanoctl.experiments._paper5 import trial_streams
    from nanoctl.sim.noise import UniformNoise

    env = gym.make("nanoctl/PendulumSwingUp-v0", quick=True).unwrapped
    cfg = env.cfg
    seed = 7
    met, kept = ex._run_controller("lqr", cfg, trials=1, seed=seed, torque_bound=cfg.torque_bound)
    res = kept[0]
    env.reset(seed=0)
    drng, _ = trial_streams(seed, 1)[0]
    env.disturbance = UniformNoise(bound=cfg.noise_bound).sample(drng, env.max_steps, 1, cfg.dt)  # the trial's d(k)
    assert np.max(np.abs(res["U"])) <= cfg.torque_bound
    ret, infos = _replay(env, res["U"] / cfg.torque_bound)
    np.testing.assert_allclose([i["omega"] for i in infos], res["X"][1:, 1], rtol=1e-12, atol=1e-12)
    assert met[0]["success"]  # the LQR lifts and holds it (docs/paper5.md), so the comparison is not trivial
    assert -ret == pytest.approx(met[0]["cost_total"], rel=1e-12)


def test_two_link_return_is_minus_the_experiments_cost_beyond_gravity_for_pd():
    from nanoctl.experiments import two_link as ex
    from nanoctl.experiments._paper5 import trial_streams
    from nanoctl.sim.noise import UniformNoise

    env = gym.make("nanoctl/TwoLinkArm-v0", quick=True).unwrapped
    cfg = env.cfg
    seed = 3
    met, res = ex._run("pd_gravity", cfg, seed=seed)
    env.reset(seed=0)
    drng, _ = trial_streams(seed, cfg.trials)[0]  # trial 0's disturbance stream
    env.disturbance = UniformNoise(bound=cfg.disturbance_bound).sample(drng, env.max_steps, 2, cfg.dt)
    assert np.max(np.abs(res["U"])) <= cfg.torque_bound
    ret, infos = _replay(env, res["U"] / cfg.torque_bound)
    np.testing.assert_allclose([i["q"] for i in infos], res["X"][1:, :2], rtol=1e-11, atol=1e-13)
    assert -ret == pytest.approx(met[0]["cost_beyond_gravity"], rel=1e-11)


def test_pickup_return_is_minus_the_experiments_cost_for_the_robust_controller():
    from nanoctl.experiments import pickup as ex

    env = gym.make("nanoctl/MicrospherePickup-v0", quick=True, config={"plant.initial_gap": 1e-7}).unwrapped
    cfg = env.cfg
    seed = 2
    traj, met = ex.simulate(cfg, "robust", seed=seed)
    assert traj.status == "ok"
    env.reset(seed=0)
    _, r_noise = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    env.disturbance = ex.draw_noise(cfg, r_noise, env.max_steps)  # the experiment's force noise of this seed
    v = traj["v"][:-1]
    assert np.max(np.abs(v)) <= env.v_max
    ret, infos = _replay(env, v / env.v_max)
    np.testing.assert_allclose([i["D_2"] for i in infos], traj["D_2"][1:], rtol=1e-9, atol=1e-15)
    assert met["contact_time_s"] is not None  # the probe reaches the sphere: contact forces are in the cost
    assert -ret == pytest.approx(met["cost"], rel=1e-9)
    assert infos[-1]["events"]["contact_time"] == pytest.approx(met["contact_time_s"])
    assert infos[-1]["events"]["captured"] == met["captured"]


def test_pushing_return_is_minus_the_experiments_cost_for_the_traditional_nn():
    from nanoctl.experiments import pushing_rl as ex
    from nanoctl.sim.noise import UniformNoise

    conf = {"sim.push_length": 1e-7, "sim.pre_s": 0.02}
    env = gym.make("nanoctl/AFMPushing-v0", config=conf).unwrapped
    cfg = env.cfg
    seed = 1
    res = ex.run_case(cfg, "traditional_nn", seed=seed)
    rng = ex.streams(seed)  # the experiment's streams of this seed: drift measurement and disturbance
    comp = ex.drift_compensator(cfg, rng["drift"])
    ref = ex.reference(cfg, env.params, env.substrate, env.t, comp.offset(env.t), comp.rate(env.t))
    env.reset(seed=0, options={"x0": np.r_[ref["pos"][0], 0.0, 0.0, 0.0]})  # at rest at A, as the experiment
    env.ref = ref
    env.disturbance = UniformNoise(bound=cfg.sim.disturbance_bound).sample(rng["disturbance"], env.max_steps, 3,
                                                                           cfg.sim.dt)
    tau = res["series"]["u"][:-1]
    a = (tau - env.ref["pos"][:-1]) / env.drive_range
    assert np.max(np.abs(a)) < 1.0
    ret, infos = _replay(env, a)
    n0 = env.n_pre  # the experiment puts the particle at A at the push start, the env when it steps from there
    np.testing.assert_allclose([i["particle"] for i in infos[n0:]], res["series"]["particle"][n0 + 1:], rtol=1e-9,
                               atol=1e-15)
    sm = res["summary"]
    assert not sm["contact_lost"] and sm["cost"] > 0
    assert -ret == pytest.approx(sm["cost"], rel=1e-9)
    assert infos[-1]["events"]["contact_lost"] == sm["contact_lost"]
