"""The paper-5 controllers hand their kernels named settings (NamedTuples), each field of its own type."""

import numpy as np

from nanoctl.control.adaptive_critic import AdaptiveCriticConfig, CriticHyper, CriticMap
from nanoctl.control.arm_model_learning import ArmHyper, ArmModelLearningConfig
from nanoctl.control.model_learning_critic import MLCHyper, ModelLearningCriticConfig
from nanoctl.observers.nn_observer import NNObserverConfig, ObserverHyper


def test_adaptive_critic_settings_by_name():
    c = AdaptiveCriticConfig(mapping="filtered", critic_rule="residual_gradient", anti_windup=True, lam=0.25,
                             wrap_angle=True, alpha_a=1)  # an int rate becomes a float: one compiled type
    mp, hp = c.map_params(), c.hyper()
    assert isinstance(mp, CriticMap) and isinstance(hp, CriticHyper)
    assert (mp.mapping, mp.lam, mp.wrap) == (1, 0.25, True)
    assert (hp.critic_rule, hp.anti_windup) == (1, True)
    assert type(hp.alpha_a) is float and hp.alpha_a == 1.0
    assert AdaptiveCriticConfig().hyper().critic_rule == 0 and AdaptiveCriticConfig().map_params().wrap is False


def test_observer_and_model_learning_settings_by_name():
    o = NNObserverConfig(kind="residual", dt=0.02, wrap_angle=True).hyper()
    assert isinstance(o, ObserverHyper) and (o.kind, o.dt, o.wrap) == (1, 0.02, True)
    h = ModelLearningCriticConfig(n_u_act=21, critic_on=False).hyper()
    assert isinstance(h, MLCHyper) and (h.n_u_act, h.critic_on) == (21, False) and type(h.n_u_act) is int
    a = ArmModelLearningConfig(dt=1e-3, settle_time=0.7).hyper()
    assert isinstance(a, ArmHyper) and a.settle_steps == 700 and type(a.settle_steps) is int
    assert np.isclose(a.dt, 1e-3) and a.critic_on is True
