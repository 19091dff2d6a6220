"""Residual policies (agents/residual.py): the base, the composition, training and loading."""

from __future__ import annotations

import numpy as np
import pytest

from agents.policy import SB3Policy
from agents.residual import ResidualBase, residual_config, residual_vec_env
from crane_env import DEFAULT_PARAMS
from crane_env.sensors import PLANT_BOUND, measure_plant, plant_entries, plant_from_entries


class ZeroModel:
    """A model whose action is always zero (the residual policy is then its base)."""

    def __init__(self, obs_dim: int):
        import gymnasium as gym

        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((*np.shape(obs)[:-1], 1), np.float32), state


def test_plant_entries_read_back_within_float32():
    rng = np.random.default_rng(0)
    for _ in range(5):
        p = measure_plant(DEFAULT_PARAMS, rng)
        q = plant_from_entries(plant_entries(p))
        for k in ("l", "l1", "rho", "m", "m1"):
            assert getattr(q, k) == pytest.approx(getattr(p, k), rel=1e-6)
        assert q.c == DEFAULT_PARAMS.c
    with pytest.raises(ValueError, match="clip bound"):
        plant_from_entries(np.array([PLANT_BOUND, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"five|5 finite"):
        plant_from_entries(np.zeros(4))


def test_residual_config_defaults_and_errors():
    assert residual_config(None) is None and residual_config(False) is None
    assert residual_config(True) == {
        "base": "tracking",
        "base_kwargs": {},
        "scale": 0.5,
        "warmup": 0,
        "zero_init": True,
        "bound": "clip",
    }
    assert residual_config({"base": "lqr", "scale": 1})["base"] == "lqr"
    assert residual_config(
        {"base_kwargs": {"limits": {"command": 0.95}}}
    ) == {  # (the default base, its arguments given)
        "base": "tracking",
        "base_kwargs": {"limits": {"command": 0.95}},
        "scale": 0.5,
        "warmup": 0,
        "zero_init": True,
        "bound": "clip",
    }
    with pytest.raises(ValueError, match=r"residual\.base_kwargs must be a mapping"):
        residual_config({"base_kwargs": 3})
    with pytest.raises(ValueError, match=r"residual\.base must be"):
        residual_config({"base": "nothing"})
    with pytest.raises(ValueError, match=r"residual\.scale"):
        residual_config({"scale": 0})
    with pytest.raises(ValueError, match="other than direct"):
        residual_config({"base": "direct"})
    with pytest.raises(ValueError, match="unknown residual key"):
        residual_config({"gain": 1})
    with pytest.raises(ValueError, match=r"residual\.bound must be one of"):
        residual_config({"bound": "wrap"})


def test_compose_clips_or_reflects_at_the_drives_limit():
    """bound: clip cuts the sum at +-1; reflect mirrors it there (a residual past the limit lowers the
    command as much as one short of it), so the executed action is symmetric about a saturated base."""
    base = np.array([1.0, 1.0, -1.0, 0.2, 0.9], np.float32)
    resid = np.array([0.4, -0.4, -0.6, 0.4, 0.6], np.float32)  # (scale 0.5: +-0.2, -0.3, 0.2, 0.3)
    clip = ResidualBase("SlewCrane-v0").compose(base, resid)
    np.testing.assert_allclose(clip, [1.0, 0.8, -1.0, 0.4, 1.0], atol=1e-6)
    reflect = ResidualBase("SlewCrane-v0", bound="reflect").compose(base, resid)
    np.testing.assert_allclose(reflect, [0.8, 0.8, -0.7, 0.4, 0.8], atol=1e-6)


@pytest.mark.parametrize(
    "env_id,sensors,name",
    [
        ("SlewCraneInformed-v0", "realistic", "tracking"),
        ("SlewCraneRandom-v0", "ideal", "tracking"),
        ("SlewCraneInformed-v0", "realistic", "adaptive"),
        ("SlewCraneRandom-v0", "realistic", "adaptive"),
    ],
)
def test_zero_residual_is_its_base_on_every_plant(env_id, sensors, name):
    """A residual policy whose network says zero drives each plant exactly as the base designed as
    the per-plant report designs it (the measured plant of an informed env, nominal when blind;
    ``adaptive`` within the measurement's errors, its commands told back as executed)."""
    from agents.per_plant import draw_plants, evaluate_plants

    base = ResidualBase(env_id, {"sensors": sensors}, base=name)
    n_obs = base.n_task_obs + (5 if base.informed else 0)
    zero = SB3Policy(ZeroModel(n_obs + 1), residual=base)
    plants = draw_plants(env_id, 2, 1_000_000, sensors=sensors, horizon=20.0)
    r = evaluate_plants(env_id, plants, baselines=[name], policies={"zero": zero}, sensors=sensors)
    assert r.time_to_usable["zero"] == r.time_to_usable[name]
    assert not base.informed or all(t is not None for t in r.time_to_usable["zero"])
    assert len(base._designs) == (3 if base.informed else 1)  # (nominal + one per measured plant)


def test_a_moves_base_is_designed_for_the_target_of_the_first_observation():
    """The move: the base plans for the target the episode's first observation gives (its remaining
    distance), and a zero residual drives the env exactly as that baseline does, to rest at the target."""
    import math

    import gymnasium as gym

    from agents.baselines import make_baseline

    kwargs = {"limits": {"free_ends": 8.0}}
    base = ResidualBase("SlewCraneMove-v0", base="tracking", base_kwargs=kwargs)
    zero = SB3Policy(ZeroModel(base.n_task_obs + 1), residual=base)
    env = gym.make("SlewCraneMove-v0", episode_seconds=20.0, max_episode_steps=400)
    obs, _ = env.reset(seed=0, options={"target_angle": 35.0})
    ref = make_baseline("tracking", DEFAULT_PARAMS, task="move", theta=math.radians(35.0), **kwargs)
    state, start, done = None, np.ones(1, bool), False
    while not done:
        a, _ = zero.predict(obs, episode_start=start)
        b, state = ref.predict(obs[None], state, start)
        assert a[0] == pytest.approx(float(b[0, 0]), abs=1e-4)  # (the target read from a float32 observation)
        obs, _, term, trunc, _ = env.step(a)
        start, done = np.zeros(1, bool), term or trunc
    assert base._ctrl[0].theta == pytest.approx(math.radians(35.0), abs=1e-6)
    assert env.unwrapped.yardsticks()["time_to_usable"] is not None


def test_a_measured_plant_the_base_cannot_be_designed_for_falls_back_to_the_nominal_one_for_the_same_target(
    monkeypatch,
):
    """An informed move whose measured plant cannot be designed for is driven by the nominal
    plant's design for the episode's own target (not the nominal design's default target), counted."""
    import math

    import gymnasium as gym

    base = ResidualBase("SlewCraneMoveInformed-v0")
    designed = base._designed

    def only_nominal(p, theta, measured):
        if p != base.nominal:
            raise ValueError("no plan for this plant")
        assert not measured  # (the nominal design is not a measured plant's)
        return designed(p, theta, measured)

    monkeypatch.setattr(base, "_designed", only_nominal)
    env = gym.make("SlewCraneMoveInformed-v0")
    obs, _ = env.reset(seed=0, options={"target_angle": 35.0})
    ctrl = base.design(obs)
    from crane_env.core.layout import OBS_DIM
    from crane_env.tasks.move import REMAINING_SCALE

    to_go = float(obs[OBS_DIM]) * REMAINING_SCALE  # (the remaining arc length at rest, rho theta [m])
    assert ctrl.params == base.nominal and ctrl.theta == pytest.approx(to_go / base.nominal.rho, rel=1e-6)
    # (the episode's target on the nominal outreach, not 90)
    assert ctrl.theta != pytest.approx(math.pi / 2, abs=0.1)
    assert base.design_failures == 1
    monkeypatch.setattr(
        base, "_designed", lambda p, theta, measured: (_ for _ in ()).throw(ValueError("never"))
    )
    with pytest.raises(ValueError, match="residual: the base 'tracking' cannot be designed"):
        base.design(obs)


def test_residual_vec_env_appends_the_base_action_and_adds_the_residual():
    from stable_baselines3.common.vec_env import VecMonitor

    from agents.baselines import make_baseline
    from crane_env.vector_env import SlewCraneSB3VecEnv

    venv = residual_vec_env(
        VecMonitor(SlewCraneSB3VecEnv(3, seed=1, episode_seconds=1.0)), ResidualBase("SlewCrane-v0")
    )
    ref = make_baseline("tracking")
    assert venv.observation_space.shape == (12,)
    obs = venv.reset()
    state, start = None, np.ones(3, bool)
    for k in range(25):  # (20 steps an episode: through an autoreset)
        a_ref, state = ref.predict(obs[:, :11], state, start)
        np.testing.assert_allclose(obs[:, 11], a_ref[:, 0], atol=1e-6)
        residual = np.full((3, 1), 0.2 * (-1) ** k, np.float32)
        obs, _, dones, infos = venv.step(residual)
        start = dones
        if dones.any():
            term = infos[0]["terminal_observation"]
            assert term.shape == (12,) and -1 <= term[11] <= 1
    venv.close()


def test_residual_cannot_be_combined_with_a_start_it_would_derail():
    from agents.rl import TrainConfig, resolve

    for other in ("kickstart", "hold_load_init", "demo_starts"):
        hp = {"residual": True, "hold_load_init": False, "demo_starts": None, other: True}
        with pytest.raises(ValueError, match=f"residual and {other}"):
            resolve(TrainConfig(env_id="SlewCrane-v0", hyperparams=hp))


def test_residual_policy_trains_saves_and_loads(tmp_path):
    """A smoke training of a residual on the measured plant's robust tracking design: the loaded
    policy observes the env's 16 entries and the base action, four times (frame stack)."""
    from agents.per_plant import check_policy
    from agents.policy import load_policy
    from agents.rl import TrainConfig, train

    cfg = TrainConfig(
        env_id="SlewCraneInformed-v0",
        n_timesteps=256,
        n_envs=2,
        eval_freq=0,
        out=tmp_path / "run",
        hyperparams={
            "n_steps": 128,
            "batch_size": 64,
            "n_epochs": 1,
            "frame_stack": 4,
            "hold_load_init": False,
            "demo_starts": None,
            "residual": {"base": "robust", "warmup": 128},
        },
        final_evaluation=False,
    )
    train(cfg)
    policy = load_policy(tmp_path / "run" / "model.zip")
    assert policy.residual is not None and policy.residual.informed and policy.n_stack == 4
    assert policy.residual.config() == {
        "base": "robust",
        "base_kwargs": {},
        "scale": 0.5,
        "warmup": 128,
        "zero_init": True,
        "bound": "clip",
    }
    assert policy.model.observation_space.shape == (4 * 17,)
    check_policy(policy, "SlewCraneInformed-v0")
    import gymnasium as gym

    env = gym.make("SlewCraneInformed-v0", sensors="realistic")
    obs, _ = env.reset(seed=3)
    a, _ = policy.predict(obs, episode_start=np.ones(1, bool))
    assert a.shape == (1,) and -1 <= a[0] <= 1
    env.close()


def test_critic_warmup_freezes_the_actor_only(tmp_path):
    """residual.warmup: for those env steps PPO's updates move the value function, not the policy."""
    import torch as th

    from agents.rl import TrainConfig, build

    cfg = TrainConfig(
        env_id="SlewCrane-v0",
        n_timesteps=256,
        n_envs=2,
        eval_freq=0,
        out=tmp_path / "run",
        hyperparams={
            "n_steps": 64,
            "batch_size": 64,
            "n_epochs": 2,
            "hold_load_init": False,
            "demo_starts": None,
            "residual": {"warmup": 10_000},
        },
    )
    model, callbacks, _, _ = build(cfg)
    pol = model.policy

    def actor():
        net = (*pol.mlp_extractor.policy_net.parameters(), *pol.action_net.parameters(), pol.log_std)
        return [p.detach().clone() for p in net]

    def critic():
        return [p.detach().clone() for p in pol.mlp_extractor.value_net.parameters()]

    a0, c0 = actor(), critic()
    # (zero_init: it starts as its base)
    assert not pol.action_net.weight.any() and not pol.action_net.bias.any()
    model.learn(256, callback=callbacks)
    assert all(th.equal(x, y) for x, y in zip(a0, actor(), strict=True))
    assert not all(th.equal(x, y) for x, y in zip(c0, critic(), strict=True))
    with pytest.raises(ValueError, match=r"residual\.warmup"):
        residual_config({"warmup": -1})
    with pytest.raises(ValueError, match=r"residual\.zero_init"):
        residual_config({"zero_init": "yes"})


def test_exploration_noise_costs_the_lp_plan_more_than_a_slower_plan():
    """PPO climbs the return of its noisy policy (agents.residual.explored_returns): without noise the
    aligned return is -time_to_usable and the LP plan beats the smoothest 4.6 s start; with a residual
    policy's noise (5 % of M_max) the LP plan loses more than the slower plan does (the whole table:
    bench/bench_smoothing.py)."""
    from agents.residual import explored_returns

    lp0 = explored_returns("SlewCrane-v1", sigma=0.0, episodes=1)
    slow0 = explored_returns("SlewCrane-v1", base_kwargs={"limits": {"duration": 4.6}}, sigma=0.0, episodes=1)
    assert lp0["usable"] == 1.0 and lp0["mean_return"] == pytest.approx(-lp0["median_ttu"], abs=0.02)
    assert lp0["mean_return"] > slow0["mean_return"]
    lp = explored_returns("SlewCrane-v1", sigma=0.1, episodes=32)
    slow = explored_returns("SlewCrane-v1", base_kwargs={"limits": {"duration": 4.6}}, sigma=0.1, episodes=32)
    assert lp0["mean_return"] - lp["mean_return"] > 5 * (slow0["mean_return"] - slow["mean_return"]) > 0
    with pytest.raises(ValueError, match="sigma must be >= 0"):
        explored_returns("SlewCrane-v1", sigma=-0.1, episodes=1)
