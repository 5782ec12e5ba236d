"""Set-up of a ``pickup`` run: the plant parameters, the named controller with its initial state, and the force noise.
"""

from __future__ import annotations

import numpy as np

from nanoctl.control import pickup_adaptive, pickup_critic, pickup_pd, pickup_robust
from nanoctl.control.pickup_step import CONTROLLER_IDS, MODULES
from nanoctl.errors import ConfigError
from nanoctl.experiments.pickup.config import Config
from nanoctl.observers.high_gain import HighGainObserver
from nanoctl.physics.adhesion import AdhesionEnvironment
from nanoctl.plants.pickup import PickupParams


def plant_params(cfg: Config) -> PickupParams:
    """The plant parameters of a configuration."""
    e = cfg.env
    env = AdhesionEnvironment(hamaker_bp=e.hamaker_bp, hamaker_bs=e.hamaker_bs, roughness=e.roughness,
                              humidity=e.humidity, surface_tension=e.surface_tension,
                              film_thickness=e.film_thickness, meniscus_radius=e.meniscus_radius,
                              relative_permittivity=e.relative_permittivity, field=e.field)
    pc = cfg.plant
    return PickupParams(m_p=pc.m_p, m_b=pc.m_b, R_b=pc.R_b, g=pc.g, theta=pc.theta, D0=pc.D0,
                        initial_gap=pc.initial_gap, env=env, contact=pc.contact,
                        contact_stiffness=pc.contact_stiffness, contact_damping_ratio=pc.contact_damping_ratio)


def controller_config(cfg: Config, name: str):
    """The configuration (``PDConfig``, ``RobustConfig``, ``CriticConfig``, ``AdaptiveConfig``) of controller ``name``."""
    pc = cfg.plant
    common = dict(sample_time=cfg.sim.sample_time, R_b=pc.R_b, theta=pc.theta, m_p=pc.m_p)
    if name == "pd":
        conf = pickup_pd.PDConfig(Lambda=cfg.pd.Lambda, kv=cfg.pd.kv, **common)
    elif name == "robust":
        r = cfg.robust
        conf = pickup_robust.RobustConfig(Lambda=r.Lambda, kv=r.kv, m_b=pc.m_b, hamaker_bs=cfg.env.hamaker_bs,
                                          hamaker_bp=cfg.env.hamaker_bp, v_max=r.v_max, beta=r.beta,
                                          bound_ratio=r.bound_ratio, fhat_form=r.fhat_form, v1_sign=r.v1_sign,
                                          saturation_test=r.saturation_test, **common)
    elif name in ("critic", "critic_hgo"):
        c = cfg.critic
        obs = HighGainObserver(eps1=cfg.hgo.eps1, eps2=cfg.hgo.eps2, hamaker_bp=cfg.env.hamaker_bp,
                               hamaker_bs=cfg.env.hamaker_bs, R_b=pc.R_b, m_b=pc.m_b, m_p=pc.m_p, g=pc.g,
                               D0=pc.D0, model=cfg.hgo.model)
        conf = pickup_critic.CriticConfig(Lambda=c.Lambda, kv=c.kv, k1=c.k1, n_action=c.n_action,
                                          n_critic=c.n_critic, action_rate=c.action_rate,
                                          critic_rate=c.critic_rate, input_scale=c.input_scale,
                                          output_feedback=(name == "critic_hgo"), observer=obs, **common)
    elif name == "adaptive":
        a = cfg.adaptive
        conf = pickup_adaptive.AdaptiveConfig(Lambda=a.Lambda, kv=a.kv, learning_rate=a.learning_rate,
                                              e_modification=a.e_modification, input_scale=a.input_scale,
                                              v_max=a.v_max, **common)
    else:
        raise ConfigError(f"unknown pick-up controller {name!r}; one of {sorted(CONTROLLER_IDS)}.")
    return conf


def controller(cfg: Config, name: str, rng: np.random.Generator):
    """``(kind_id, config, c, s0)`` for the named controller (its random input weights drawn from ``rng``)."""
    conf = controller_config(cfg, name)
    st = MODULES[name].init(conf, rng)
    return CONTROLLER_IDS[name], conf, conf.gains(), st.as_array()


def draw_noise(cfg: Config, rng: np.random.Generator, n: int) -> np.ndarray:
    """Gaussian force noise (Sec. VI, paper 1) per sub-step, held for ``noise_sample_time`` (>= one sub-step)."""
    m = n * cfg.sim.substeps
    h = cfg.sim.sample_time / cfg.sim.substeps
    hold = max(1, int(round(cfg.sim.noise_sample_time / h)))
    k = -(-m // hold)
    w = rng.normal(0.0, np.sqrt(cfg.sim.noise_variance), size=(k, 2))
    return np.repeat(w, hold, axis=0)[:m]
