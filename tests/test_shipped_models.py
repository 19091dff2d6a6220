"""Every shipped model (agents/models/ppo_*.zip) loads with SB3's own API and acts as the project's loader.

``agents.policy.load_sb3`` (and, spelled out, ``PPO.load`` + ``VecNormalize.load`` over
``DummyVecEnv([lambda: make_sb3_env(...)])``, the residual models' env wrapped in
``agents.residual.ResidualEnv``) drives the nominal plant as ``agents.policy.load_policy``'s
controller does, step by step; the residual models do not load onto the bare registered env.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack, VecNormalize

import agents
from agents.policy import load_policy, load_sb3, make_sb3_env, model_path, stats_path
from agents.residual import ResidualEnv

MODELS = sorted((Path(agents.__file__).parent / "models").glob("ppo_*.zip"))
STEPS = 100


def card(path: Path) -> dict:
    """The training configuration on model ``path``'s card (``ppo_<id>.yml``)."""
    return yaml.safe_load(path.with_suffix(".yml").read_text())["config"]


def test_every_env_has_its_shipped_model():
    assert len(MODELS) == 9
    for path in MODELS:
        assert model_path(card(path)["env_id"]) == path


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_shipped_model_loads_with_sb3_and_acts_as_load_policy(path):
    cfg = card(path)
    hp, env_id = cfg["hyperparams"], cfg["env_id"]
    residual = hp.get("residual") is not None
    n_stack = hp.get("frame_stack", 1)
    # (the move at 90 degrees: the target its base is designed for when loaded, no second design)
    options = {"target_angle": 90.0} if gym.spec(env_id).kwargs["task"] == "move" else None

    # the one documented call: SB3's objects, the nominal plant
    model, venv = load_sb3(env_id, randomize=False)
    assert isinstance(model, PPO)
    assert isinstance(venv, VecFrameStack if n_stack > 1 else VecNormalize)
    venv.seed(0)
    venv.set_options(options)
    obs = venv.reset()

    # the project's loader on the same env (the card's env_kwargs, the nominal plant, seed 0)
    policy = load_policy(path)
    env = gym.make(env_id, **{**(hp.get("env_kwargs") or {}), "randomize": False})
    raw, _ = env.reset(seed=0, options=options)
    for t in range(STEPS):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, done, info = venv.step(action)
        command = info[0]["command"] if residual else np.clip(action[0], -1.0, 1.0)
        expected, _ = policy.predict(raw, episode_start=np.array([t == 0]))
        np.testing.assert_allclose(
            np.reshape(command, -1), np.reshape(expected, -1), atol=1e-6, err_msg=f"{t}"
        )
        raw, _, terminated, truncated, _ = env.step(expected)
        assert not done[0] and not (terminated or truncated)  # (one episode)

    # spelled out: SB3's own load onto the documented wrapper, no shape error
    single = make_sb3_env(path)
    assert isinstance(single, ResidualEnv) == residual
    if residual:
        assert single.action_space == spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        assert single.observation_space.shape == (single.env.observation_space.shape[0] + 1,)
    plain = VecNormalize.load(str(stats_path(path)), DummyVecEnv([lambda: single]))
    plain.training, plain.norm_reward = False, False
    stacked = VecFrameStack(plain, n_stack) if n_stack > 1 else plain
    loaded = PPO.load(str(path), env=stacked, device="cpu")
    stacked.set_options(options)
    action, _ = loaded.predict(stacked.reset(), deterministic=True)
    stacked.step(action)

    # the bare registered env: the residual models' statistics do not fit it (the issue)
    if residual:
        with pytest.raises((ValueError, AssertionError)):
            VecNormalize.load(str(stats_path(path)), DummyVecEnv([lambda: gym.make(env_id)]))


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version:UserWarning")
def test_residual_env_passes_gymnasiums_checker_and_its_spec_makes_a_twin():
    from gymnasium.utils.env_checker import check_env

    env = make_sb3_env("SlewCraneStop-v0")
    check_env(env, skip_render_check=True)  # (spaces, seeded reset and step determinism, close)
    twin = env.spec.make()
    assert isinstance(twin, ResidualEnv) and twin.base is not env.base
    assert twin.base.config() == env.base.config() and twin.base.env_id == env.base.env_id
    a, _ = twin.reset(seed=3)
    b, _ = env.reset(seed=3)
    np.testing.assert_array_equal(a, b)
