"""The aligned reward of the ``-v1`` envs (spec §11, ``crane_env/core/account.py``): the return is the
yardstick, an early end never pays, the single env equals the vector env."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import crane_env
from crane_env import DEFAULT_PARAMS, RewardConfig
from crane_env.core.account import Account
from crane_env.env import SlewCraneEnv

P = DEFAULT_PARAMS
HOLD = P.M0 / P.M_max


def episode(env_id: str, actions, **kwargs) -> tuple[float, dict, bool, int]:
    """The return, the last info, whether it terminated and its steps for ``actions`` (a list, then
    ``M0``; or a function of the step and the observation)."""
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0)
    total, k, done = 0.0, 0, False
    while not done:
        a = actions(k, obs) if callable(actions) else (actions[k] if k < len(actions) else HOLD)
        obs, r, terminated, truncated, info = env.step(np.array([a], np.float32))
        total += float(r)
        k += 1
        done = terminated or truncated
    env.close()
    return total, info, terminated, k


def lp_commands(task: str, theta: float = 0.0) -> np.ndarray:
    from agents.baselines.optimal import lp_limit

    _, commands = lp_limit(P, task=task, theta=math.radians(theta))
    return commands / P.M_max


def baseline(env_id: str, name: str, **kwargs) -> tuple[float, dict, bool, int]:
    """:func:`episode` of the baseline ``name`` (designed for the nominal plant)."""
    from agents.baselines.registry import make_baseline

    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    theta = {"theta": base.target_angle} if base.task.target_position else {}
    ctrl = make_baseline(name, P, task=base.task, **theta)
    total, k, done, state = 0.0, 0, False, None
    while not done:
        a, state = ctrl.predict(obs, state=state, episode_start=np.array([k == 0]), deterministic=True)
        obs, r, terminated, truncated, info = env.step(np.asarray(a, np.float32).reshape(1))
        total += float(r)
        k += 1
        done = terminated or truncated
    env.close()
    return total, info, terminated, k


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [("SlewCrane-v1", {}), ("SlewCraneStop-v1", {}), ("SlewCraneMove-v1", {"target_angle": 60.0})],
)
def test_the_return_of_a_usable_episode_is_minus_its_time_to_usable(env_id, kwargs):
    times = {}
    for name in ("optimal", "lqr", "ramp"):
        R, info, terminated, _ = baseline(env_id, name, **kwargs)
        t_usable = info["yardsticks"]["time_to_usable"]
        assert not terminated and math.isfinite(t_usable)
        assert R == pytest.approx(-t_usable, abs=1e-9)
        times[name] = t_usable
    assert times["optimal"] == min(times.values())  # the limit on top


def test_never_usable_episodes_and_early_ends_rank_below_every_usable_one():
    T = 20.0  # the start-up's horizon [s]
    worst_usable = -(T - 10.0)  # a usable start-up enters its final run by 10 s
    R_direct, info, _, _ = episode("SlewCrane-v1", lambda k, o: 1.0 if k < 40 else HOLD)  # full torque, 2 s
    assert info["yardsticks"]["time_to_usable"] == math.inf and R_direct <= -T < worst_usable
    R_full, _, _, _ = episode("SlewCrane-v1", lambda k, o: 1.0)  # full torque held throughout
    assert R_full <= -T

    def pump(k: int, obs: np.ndarray) -> float:  # push with the gripper rope's swing: the sway grows
        return 1.0 if k == 0 else float(np.sign(obs[6]))

    R_pump, _, terminated, k = episode("SlewCrane-v1", pump)
    assert terminated and k < 400  # the sway limit ends it
    # at least what staying outside the band to the horizon, never usable, costs
    assert R_pump <= -T - T + 1e-9
    # the overspeed trip of the move (1.02 w): a faster move is never usable
    R_fast, _, tripped, _ = episode(
        "SlewCraneMove-v1", lambda k, o: 1.0 if k < 60 else 0.0, target_angle=60.0
    )
    R_lp, _, _, _ = baseline("SlewCraneMove-v1", "optimal", target_angle=60.0)
    assert tripped and R_fast < -60.0 < R_lp


def test_an_early_end_costs_at_least_the_rest_of_the_horizon_outside_the_band():
    cfg = RewardConfig.aligned()
    acct = Account(cfg, crane_env.make_task("start"), 0.05, 400)
    y = [0.0] * 40
    y[0] = -1.0  # standing still: speed error -1 (50 band units)
    y[8] = -50.0
    t_r = acct.time_scale(DEFAULT_PARAMS, DEFAULT_PARAMS.omega_star)
    carry = acct.begin(y, t_r)
    _, carry = acct.step(y, carry, 1)
    cut = acct.settle(carry, 1, True, False)
    # staying outside to the horizon, never usable, with the lowest potential at the end
    stay = -0.05 * 399 - 20.0 + (acct.lowest(t_r) - carry[1])
    assert cut <= stay + 1e-12


def test_the_single_env_equals_the_vector_env():
    n = 3
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (450, n)).astype(np.float32)
    actions[:, 0] = np.r_[lp_commands("start"), np.full(450, HOLD)][:450]
    vec = gym.make_vec("SlewCrane-v1", num_envs=n, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    R_vec = [[0.0] for _ in range(n)]
    for a in actions:
        _, r, terminated, truncated, _ = vec.step(a[:, None])
        for i in range(n):
            R_vec[i][-1] += float(r[i])
            if terminated[i] or truncated[i]:
                R_vec[i].append(0.0)
    for i in range(n):
        env = SlewCraneEnv()
        env.reset(seed=0)
        R, done = [0.0], False
        for a in actions[:, i]:
            if done:  # NEXT_STEP: the vector env ignores the action after an end, and restarts
                env.reset()
                R.append(0.0)
                done = False
                continue
            _, r, te, tr, _ = env.step(np.array([a], np.float32))
            R[-1] += float(r)
            done = te or tr
        assert len(R) >= 2 and np.allclose(R, R_vec[i], atol=1e-9)  # (an end and a restart each)


def test_the_reward_argument_and_the_versions():
    assert gym.spec("SlewCrane-v0").kwargs["reward"] == "v0"
    assert "reward" not in gym.spec("SlewCrane-v1").kwargs
    assert gym.spec("SlewCraneMove-v1").kwargs["overspeed_trip"] == 0.02
    assert SlewCraneEnv().config.reward_config == RewardConfig.aligned()
    assert not RewardConfig.aligned().legacy and RewardConfig().legacy
    with pytest.raises(ValueError, match="reward must be one of"):
        SlewCraneEnv(reward="v2")
    with pytest.raises(ValueError, match="gamma"):
        RewardConfig.aligned(gamma=1.5)
    with pytest.raises(ValueError, match="settle"):
        RewardConfig(settle=1)
    env = SlewCraneEnv(reward_config={"potential": 0.0})  # a field of the aligned reward overridden
    assert env.config.reward_config == RewardConfig.aligned(potential=0.0)


def test_the_move_has_its_own_potential_scale_and_a_user_may_override_it():
    from crane_env.tasks.move import MoveTask

    assert MoveTask.aligned_reward == {"potential": 2.0}
    for env_id in ("SlewCraneMove-v1", "SlewCraneMoveRandom-v1"):
        assert gym.make(env_id).unwrapped.config.reward_config == RewardConfig.aligned(potential=2.0)
    vec = gym.make_vec("SlewCraneMove-v1", num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.unwrapped.config.reward_config == RewardConfig.aligned(potential=2.0)
    moved = gym.make("SlewCraneMove-v1", reward_config={"potential": 100.0}).unwrapped
    assert moved.config.reward_config == RewardConfig.aligned()
    # the -v0 move keeps its own reward; the other tasks' aligned ids the preset
    assert gym.make("SlewCraneMove-v0").unwrapped.config.reward_config.legacy
    assert gym.make("SlewCraneStop-v1").unwrapped.config.reward_config == RewardConfig.aligned()


def test_the_last_step_reports_the_episodes_limit_and_ratio():
    from crane_env.limit import episode_limit

    _, info, _, _ = baseline("SlewCrane-v1", "optimal")
    assert info["limit_s"] == pytest.approx(3.95) and info["limit_s"].dtype == np.float64
    assert info["ratio"] == pytest.approx(info["yardsticks"]["time_to_usable"] / 3.95)  # about 0.95
    assert 0.9 < info["ratio"] < 1.0
    _, info, _, _ = episode("SlewCrane-v1", lambda k, o: HOLD)  # never usable
    assert info["ratio"] == math.inf
    # a drawn plant: off by default (an LP per episode), on for evaluation
    _, info, _, _ = episode("SlewCraneRandom-v1", lambda k, o: HOLD)
    assert "limit_s" not in info
    env = gym.make("SlewCraneRandom-v1", limit=True)
    env.reset(seed=3)
    p = env.unwrapped.params
    for _ in range(400):
        *_, info = env.step(np.array([HOLD], np.float32))
    assert info["limit_s"] == pytest.approx(episode_limit(p, "start"))
    vec = gym.make_vec(
        "SlewCrane-v1", num_envs=2, vectorization_mode="vector_entry_point", episode_yardsticks=True
    )
    vec.reset(seed=0)
    for _ in range(400):
        *_, info = vec.step(np.full((2, 1), HOLD, np.float32))
    assert info["limit_s"].tolist() == pytest.approx([3.95, 3.95]) and info["_ratio"].all()
    assert info["ratio"].tolist() == [math.inf, math.inf]
    with pytest.raises(ValueError, match="limit must be"):
        SlewCraneEnv(limit="yes")


def test_a_graded_charge_keeps_the_return_exact():
    """``graded``: a step just outside the band costs less than one far from it; the settlement still
    makes a usable episode's return ``-time_to_usable`` and a never-usable one's at most ``-T``."""
    for name in ("optimal", "ramp"):
        R, info, _, _ = baseline("SlewCrane-v1", name, reward_config={"graded": True})
        assert R == pytest.approx(-info["yardsticks"]["time_to_usable"], abs=1e-9)
    R_hold, _, _, _ = episode("SlewCrane-v1", lambda k, o: HOLD, reward_config={"graded": True})
    assert R_hold <= -20.0
    with pytest.raises(ValueError, match="graded"):
        RewardConfig(graded=1)


def test_the_potential_at_either_scale_keeps_the_return_exact():
    """The aligned preset's potential (100 times the rigid crane's time, 50 s terms, the linear
    oscillation term: docs/experiments.md) and the 100 times smaller one it replaced: each telescopes,
    so a usable episode returns ``-time_to_usable`` and a never-usable one less than every usable one;
    holding still and a swinging kick are both never usable."""
    preset = RewardConfig.aligned()
    assert preset.potential == 100 and preset.potential_band == 50 and preset.potential_oscillation_lin == 50
    small = RewardConfig.aligned(
        potential=1.0, potential_band=0.5, potential_oscillation=0.5, potential_oscillation_lin=0.0
    )
    for cfg in (preset, small):
        for name in ("optimal", "lqr"):
            R, info, _, _ = baseline("SlewCrane-v1", name, reward_config=cfg)
            assert R == pytest.approx(-info["yardsticks"]["time_to_usable"], abs=1e-9)
        R_hold, _, _, _ = episode("SlewCrane-v1", lambda k, o: HOLD, reward_config=cfg)
        R_kick, _, _, _ = episode("SlewCrane-v1", [1.0] * 40, reward_config=cfg)  # 2 s of full torque
        assert R_hold <= -20.0 and R_kick <= -20.0
    with pytest.raises(ValueError, match="potential_oscillation_lin"):
        RewardConfig(potential_oscillation_lin=-1.0)
