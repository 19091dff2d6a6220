"""SlewCraneEnv: Gymnasium/SB3 conformance, physics through the env, reward design, bad input."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import linprog

import crane_env
from crane_env import DEFAULT_PARAMS, dynamics, metrics, task
from crane_env.env import SlewCraneEnv, state_from_observation

P = DEFAULT_PARAMS
HOLD = P.M0 / P.M_max  # the action that holds the load


def act(a: float) -> np.ndarray:
    return np.array([a], dtype=np.float32)


def run(env, actions, n: int | None = None):
    """Step ``env`` (after a reset) with ``actions`` (then holding); returns rewards and the last info."""
    n = len(actions) if n is None else n
    rewards, info = [], {}
    for k in range(n):
        a = actions[k] if k < len(actions) else HOLD
        _, r, terminated, truncated, info = env.step(np.array([a], dtype=np.float64))
        rewards.append(r)
        if terminated or truncated:
            break
    return np.array(rewards), info


# --------------------------------------------------------------------------- registration, checkers
def test_registered_specs():
    for env_id, randomize in (
        ("SlewCrane-v1", False),
        ("SlewCraneRandom-v1", True),
        ("SlewCrane-v0", False),
        ("SlewCraneRandom-v0", True),
    ):
        spec = gym.spec(env_id)
        assert spec.entry_point == "crane_env.env:SlewCraneEnv"
        assert spec.vector_entry_point == "crane_env.vector_env:SlewCraneVectorEnv"
        assert spec.max_episode_steps == 400
        assert spec.kwargs.get("randomize", False) is randomize


@pytest.mark.parametrize("env_id", ["SlewCrane-v1", "SlewCraneRandom-v1", "SlewCrane-v0"])
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_gymnasium_check_env_without_warnings(env_id, render_mode):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with deprecated(env_id):
            env = gym.make(env_id, render_mode=render_mode)
        check_env(env.unwrapped)  # includes the render checks of every declared mode (human: headless)
        env.close()


@pytest.mark.parametrize("env_id", ["SlewCrane-v1", "SlewCraneRandom-v1", "SlewCrane-v0"])
def test_sb3_check_env_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with deprecated(env_id):
            env, rendering = gym.make(env_id), gym.make(env_id, render_mode="rgb_array")
        check_env(env, warn=True)
        check_env(rendering.unwrapped, warn=True, skip_render_check=False)


def deprecated(env_id: str):
    """The one warning a ``-v0`` id gives at ``gym.make`` (Gymnasium's: a newer version exists)."""
    import contextlib

    if env_id.endswith("-v0"):
        return pytest.warns(DeprecationWarning, match="out of date")
    return contextlib.nullcontext()


def test_spaces():
    env = gym.make("SlewCrane-v0")
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    obs_space = env.observation_space
    assert obs_space.dtype == np.float32 and obs_space.shape == (task.OBS_DIM,)
    assert np.all(np.isfinite(obs_space.low)) and np.all(np.isfinite(obs_space.high))
    assert np.all(obs_space.high <= 50) and np.all(obs_space.low == -obs_space.high)


# --------------------------------------------------------------------------- physics through the env
def test_start_state_and_holding_the_load_keeps_the_crane_at_rest():
    env = SlewCraneEnv()
    obs, info = env.reset(seed=0)
    x0 = dynamics.initial_state(P)  # eq. 17
    np.testing.assert_array_equal(env.state, x0)
    expected = np.zeros(task.OBS_DIM, np.float32)
    expected[[0, 1, 8]] = -1.0  # standing: -100 % speed, saturated zoom
    expected[2] = expected[3] = HOLD  # M = Mc = M0
    np.testing.assert_allclose(obs, expected, atol=1e-7)
    assert info == {
        "d_g": 0.0,
        "d_p": 0.0,
        "M": P.M0,
        "Mc": P.M0,
        "crane_speed": 0.0,
        "time": 0.0,
        "sway_limit": False,
        "non_finite": False,
    }
    rewards, _ = run(env, [HOLD] * 100)
    np.testing.assert_allclose(env.state, x0, atol=1e-12)  # M0 holds the pre-strained transmission
    # the aligned reward at rest: dt outside the band per step, and the first step's potential (standing
    # still: the progress and band terms at 1, no oscillation) from Phi(y_0) := 0
    t_rigid, t_band = env._carry[4], env._account.t_band
    np.testing.assert_allclose(rewards, [-0.05 - t_rigid - t_band] + [-0.05] * 99, atol=1e-9)
    env = SlewCraneEnv(reward="v0")
    env.reset(seed=0)
    rewards, _ = run(env, [HOLD] * 100)
    cfg = task.RewardConfig()
    rest = (cfg.cost_cap - cfg.w_speed_log - cfg.w_speed_lin) / cfg.scale  # at rest: L(z_s) = e = 1, no bonus
    np.testing.assert_allclose(rewards, rest, atol=1e-9)


def test_control_step_equals_the_plants_rk4_substeps():
    env = SlewCraneEnv(record_substeps=True)
    env.reset()
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, 30)
    run(env, actions)
    x = dynamics.initial_state(P)
    for a in actions:  # plain RK4 on eq. 16 + the current loop, 10 substeps of 5 ms
        for _ in range(10):
            x = crane_env.rk4_step(dynamics.torque_drive_rhs, x, 0.005, a * P.M_max, P)
    np.testing.assert_allclose(env.state, x, rtol=1e-9, atol=1e-12)
    roll = env.rollout()
    assert len(roll.t) == 30 * 10 + 1 and roll.t[-1] == pytest.approx(1.5)
    np.testing.assert_allclose(env.commands, actions * P.M_max)


def test_observation_reward_and_info_follow_the_batched_definitions():
    env = SlewCraneEnv(reward="v0")  # (the v0 reward's batched definition: reward_from_outputs)
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    states, obs_list, rewards, infos = [env.state], [], [], []
    for a in rng.uniform(-1, 1, 120):
        obs, r, _, _, info = env.step(act(a))
        states.append(env.state)
        obs_list.append(obs)
        rewards.append(r)
        infos.append(info)
    X = np.array(states)
    y = task.outputs(X, P, P.omega_star)
    np.testing.assert_allclose(np.array(obs_list), task.observation(y[1:]), rtol=1e-6, atol=1e-7)
    m = y[:, task.O_M]
    r_batched = task.reward_from_outputs(y[1:], m[:-1], task.RewardConfig())
    np.testing.assert_allclose(rewards, r_batched, rtol=0, atol=1e-12)
    roll = env.rollout()
    for name in ("d_g", "d_p", "M", "Mc"):
        np.testing.assert_allclose([i[name] for i in infos], getattr(roll, name)[1:], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose([i["crane_speed"] for i in infos], roll.beta_d[1:], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose([i["time"] for i in infos], roll.t[1:])


def test_torque_reserve_term_charges_only_the_torque_above_the_reserve():
    base = task.RewardConfig(w_torque_rate=0.0)
    cfg = task.RewardConfig(w_torque_rate=0.0, w_torque_reserve=1.0, torque_reserve=0.95)
    y = np.zeros(task.N_OUT)
    y[task.O_SPEED], y[task.O_ZS] = -0.5, -25.0  # half speed, out of the band
    for m, extra in ((0.5, 0.0), (-0.95, 0.0), (0.975, 0.5), (-1.0, 1.0)):
        y[task.O_M] = m
        r0, r = task.reward(list(y), m, base), task.reward(list(y), m, cfg)
        assert (r0 - r) * cfg.scale == pytest.approx(extra)
        assert task.reward_from_outputs(y[None], np.array([m]), cfg)[0] == pytest.approx(r, abs=1e-15)
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="torque_reserve"):
            task.RewardConfig(torque_reserve=bad)


def test_reward_is_bounded_and_the_scalar_path_equals_the_batched_one():
    rng = np.random.default_rng(0)
    cfg = task.RewardConfig()
    scale = np.array(
        [2, 2, 1, 2, 5, 5, 5, 5, 3, 3, 3, 3, 1, 1, 1]
        + [2] * task.N_OSC
        + [1] * (task.N_OUT - 15 - task.N_OSC)
    )
    y = rng.normal(size=(5000, task.N_OUT)) * scale
    y[::7, [task.O_ZS, task.O_ZG, task.O_ZP]] *= 0.1  # visit the band too
    y[::7, task.O_OSC : task.O_OSC + task.N_OSC] *= 0.1
    y[::11, task.O_ZC] = 30.0  # and the cost cap
    m_prev = rng.uniform(-1, 1, 5000)
    batched = task.reward_from_outputs(y, m_prev, cfg)
    scalar = [task.reward(list(row), mp, cfg) for row, mp in zip(y, m_prev, strict=True)]
    np.testing.assert_allclose(batched, scalar, rtol=0, atol=1e-14)
    assert batched.min() >= 0.0 and batched.max() <= 1.0
    ideal = np.zeros(task.N_OUT)  # at the target speed, still, steady torque
    assert task.reward(list(ideal), 0.0, cfg) == pytest.approx(1.0)


def test_state_from_observation_inverts_the_observation():
    rng = np.random.default_rng(2)
    for params, w in ((P, P.omega_star), (P.replace(b2=2e4, l=4.0, rho=20.0), 0.08)):
        x = rng.normal(size=(200, 9)) * [3e-3, 1e-2, 1e-2, 1e-2, 0.05, 0.05, 0.05, 0.05, 5e4]
        x[:, :4] += rng.uniform(0, 2, (200, 1))  # the absolute angle is not observable
        obs = task.observation(task.outputs(x, params, w))
        xr = state_from_observation(obs, params, w)
        rel = x.copy()
        rel[:, :4] -= x[:, 1:2]  # beta = 0
        scale = np.array([3e-3, 1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.1, 0.1, 2e5])
        np.testing.assert_allclose(xr / scale, rel / scale, atol=2e-6)
        assert np.all(xr[:, 1] == 0.0)
    with pytest.raises(ValueError, match="obs"):
        state_from_observation(np.zeros(5), P)


def test_sway_limit_terminates_with_an_info_flag():
    p = P.replace(rho=35.0, l1=6.0, l=3.0)
    env = SlewCraneEnv(params=p, episode_seconds=40.0)
    env.reset()
    w = p.natural_frequencies[1]  # pump the slow pendulum mode with bang-bang torque
    actions = [1.0 if math.sin(w * 0.05 * k) > 0 else -1.0 for k in range(800)]
    rewards, info = run(env, actions)
    assert len(rewards) < 800 and info["sway_limit"] and not info["non_finite"]
    assert max(abs(info["d_g"]) / p.l1, abs(info["d_p"] - info["d_g"]) / p.l) > task.SWAY_LIMIT
    assert "yardsticks" in info


def test_non_finite_state_terminates_with_a_valid_observation():
    env = SlewCraneEnv()
    env.reset()
    env._z[5] = np.nan  # (white box: a blown-up state cannot be reached with valid parameters)
    obs, r, terminated, _truncated, info = env.step(act(0.5))
    # the aligned reward: an early end costs the rest of the horizon outside the band, never usable
    assert (
        terminated
        and info["non_finite"]
        and r == pytest.approx(-0.05 * 399 - 20.0 + env._account.lowest(env._carry[4]))
    )
    assert obs in env.observation_space


def test_unstable_rk4_substep_is_refused():
    with pytest.raises(ValueError, match="n_substeps"):
        SlewCraneEnv().reset(options={"c": 1e12})  # drive mode ~1300 rad/s: RK4 at 5 ms diverges
    env = SlewCraneEnv(n_substeps=400)
    env.reset(options={"c": 1e12})


# --------------------------------------------------------------------------- episodes, recording, yardsticks
def test_truncation_and_yardsticks_at_the_end():
    env = gym.make("SlewCrane-v0")
    env.reset(seed=0)
    n, info = 0, {}
    truncated = False
    while not truncated:
        _, _, terminated, truncated, info = env.step(act(0.3))
        assert not terminated
        assert ("yardsticks" in info) == truncated
        n += 1
    assert n == 400
    expected = metrics.yardsticks(env.unwrapped.rollout(), P)
    assert info["yardsticks"] == pytest.approx(metrics.to_info(expected), nan_ok=True)
    assert set(expected) == set(metrics.METRIC_UNITS)


def test_info_yardsticks_are_numeric_inf_where_not_reached():
    """No ``None`` and no NaN in info (tianshou's buffer and torchrl's batched envs stack infos;
    tianshou's NaN guard refuses NaN): a yardstick not reached is inf (never)."""
    env = gym.make("SlewCrane-v0")
    env.reset(seed=0)
    info = {}
    for _ in range(400):  # holding the load: never reaches 95 % speed, never usable
        *_, info = env.step(np.array([HOLD], np.float32))
    y = info["yardsticks"]
    assert all(type(v) is float for v in y.values()), y
    assert y["t95"] == math.inf and y["time_to_usable"] == math.inf and np.isfinite(y["energy"])
    assert all(hasattr(v, "dtype") for k, v in info.items() if k != "yardsticks")  # (torchrl's reader)
    assert env.unwrapped.yardsticks()["t95"] is None  # the JSON-ready dict of reports keeps None


def test_long_episodes_with_substeps_through_make():
    env = gym.make("SlewCrane-v1", episode_seconds=40, max_episode_steps=800, record_substeps=True)
    ref = SlewCraneEnv(episode_seconds=40.0)
    env.reset(seed=0)
    ref.reset(seed=0)
    rng = np.random.default_rng(5)
    for k in range(800):
        a = act(rng.uniform(-1, 1))
        o1, r1, _, tr1, _ = env.step(a)
        o2, r2, _, tr2, _ = ref.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and tr1 == tr2 == (k == 799)
    roll = env.unwrapped.rollout()
    assert len(roll.t) == 8001 and roll.t[-1] == pytest.approx(40.0)
    np.testing.assert_allclose(roll.beta_d[::10], ref.rollout().beta_d, rtol=1e-12, atol=1e-15)
    assert env.unwrapped.commands.shape == (800,)


def test_stepping_past_the_end_keeps_recording():
    env = SlewCraneEnv(episode_seconds=1.0)
    env.reset()
    rewards, info = run(env, [0.5] * 20)
    assert len(rewards) == 20 and "yardsticks" in info
    for _ in range(30):
        env.step(act(0.5))
    assert len(env.rollout().t) == 51 and env.commands.shape == (50,)


def test_same_seed_same_trajectory():
    def trajectory(seed):
        env = gym.make("SlewCraneRandom-v0")
        env.action_space.seed(seed)
        out = [env.reset(seed=seed)[0]]
        for _ in range(50):
            obs, r, *_ = env.step(env.action_space.sample())
            out += [obs, np.array([r])]
        return np.concatenate(out), env.unwrapped.params

    a, pa = trajectory(7)
    b, pb = trajectory(7)
    _c, pc = trajectory(8)
    np.testing.assert_array_equal(a, b)
    assert pa == pb and pa != pc


# --------------------------------------------------------------------------- reset options, randomisation
def test_reset_options_override_for_one_episode():
    env = SlewCraneEnv()
    env.reset(options={"m": 3000.0, "target_speed": 0.05})
    assert env.params.m == 3000.0 and env.target_speed == 0.05
    _obs, _ = env.reset()
    assert env.params == P and env.target_speed == P.omega_star


def test_randomised_parameters_within_ranges_and_overridable():
    env = SlewCraneEnv(randomize=True)
    seen = []
    for seed in range(20):
        env.reset(seed=seed)
        p = env.params
        for name, (lo, hi) in task.DEFAULT_PARAM_RANGES.items():
            assert lo <= getattr(p, name) <= hi
        assert 0.8 * P.c <= p.c <= 1.2 * P.c
        assert p.J == P.J and p.M0 == P.M0
        seen.append(p.m)
    assert np.std(seen) > 300  # really drawn
    env.reset(seed=0, options={"param_ranges": {"m": (1500.0, 1500.0), "c": None}, "l": 4.0})
    assert env.params.m == 1500.0 and env.params.c == P.c and env.params.l == 4.0
    env = SlewCraneEnv(randomize=True, param_ranges={"rho": (20.0, 21.0)})
    env.reset(seed=1)
    assert 20.0 <= env.params.rho <= 21.0


def test_initial_state_option_continues_the_trajectory():
    """A reset to the state an episode reached continues it exactly (observation, reward, state; the
    v0 reward: the aligned one's potential starts at 0 in each episode)."""
    env = SlewCraneEnv(reward="v0")
    env.reset(seed=0)
    run(env, [0.8] * 30)
    x = env.state
    expected = env.step(act(0.3))
    env2 = SlewCraneEnv(reward="v0")
    obs, info = env2.reset(seed=0, options={"initial_state": x, "m": P.m})
    np.testing.assert_allclose(state_from_observation(obs, P), x, rtol=0, atol=1e-3 * np.abs(x).max())
    assert info["time"] == 0.0 and info["crane_speed"] == x[5]
    got = env2.step(act(0.3))
    np.testing.assert_array_equal(got[0], expected[0])
    assert got[1] == expected[1]
    np.testing.assert_array_equal(env2.state, env.state)
    env2.reset()  # the next reset starts from rest again
    rest = SlewCraneEnv(reward="v0")
    rest.reset(seed=0)
    np.testing.assert_array_equal(env2.state, rest.state)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"initial_state": [0.0] * 8}, "initial_state.*shape"),
        ({"initial_state": [float("nan")] * 9}, "initial_state.*finite"),
        ({"initial_state": "rest"}, "initial_state"),
        ({"mass": 1.0}, "unknown reset option"),
        ({"m": -5.0}, "CraneParams.m"),
        ({"m": "heavy"}, "CraneParams.m"),
        ({"M0": 1e6}, "M0"),
        ({"target_speed": 0.0}, "target_speed"),
        ({"target_speed": float("nan")}, "target_speed"),
        ({"param_ranges": {"m": (1.0, 2.0)}}, "randomize"),
        ("m=3", "options"),
    ],
)
def test_bad_reset_options_raise(options, match):
    with pytest.raises(ValueError, match=match):
        SlewCraneEnv().reset(options=options)


@pytest.mark.parametrize(
    "ranges, match",
    [
        ({"mass": (1, 2)}, "unknown"),
        ({"m": (3.0, 1.0)}, "low <= high"),
        ({"m": 5.0}, "low, high"),
        ({"m": (1, np.inf)}, "finite"),
    ],
)
def test_bad_param_ranges_raise(ranges, match):
    with pytest.raises(ValueError, match=match):
        SlewCraneEnv(randomize=True).reset(options={"param_ranges": ranges})
    with pytest.raises(ValueError, match=match):
        SlewCraneEnv(randomize=True, param_ranges=ranges)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("inf")}, "dt"),
        ({"n_substeps": 0}, "n_substeps"),
        ({"n_substeps": 2.5}, "n_substeps"),
        ({"episode_seconds": 1.01}, "episode_seconds"),
        ({"target_speed": -1.0}, "target_speed"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"param_ranges": {"m": (1.0, 2.0)}}, "randomize"),
        ({"params": {"m": 1.0}}, "params"),
        ({"reward_config": {"w_speed": 1.0}}, "RewardConfig"),
        ({"reward_config": {"w_offset": -1.0}}, "w_offset"),
    ],
)
def test_bad_constructor_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SlewCraneEnv(**kwargs)


# --------------------------------------------------------------------------- actions
@pytest.mark.parametrize(
    "action",
    [
        np.array([np.nan], np.float32),
        np.array([np.inf]),
        np.array([0.1, 0.2]),
        np.array(0.1),
        np.zeros((1, 1)),
        0.3,
        "a",
        None,
    ],
)
def test_bad_actions_raise(action):
    env = SlewCraneEnv()
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_out_of_range_actions_are_clipped():
    a, b = SlewCraneEnv(), SlewCraneEnv()
    a.reset(), b.reset()
    for big, one in ((5.0, 1.0), (-7.0, -1.0)):
        oa = a.step(np.array([big]))[0]
        ob = b.step(np.array([one]))[0]
        np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(a.commands, [P.M_max, -P.M_max])
    assert a.step([0.2])[0] is not None  # array-likes of shape (1,) are accepted


# ---------------------------------------------------------------- the reward ranks starts like the yardsticks
def zero_residual_plan(p, K: int, dt: float = 0.05) -> np.ndarray | None:
    """A start that ends at rest relative to the jib at omega* after K steps: linear programming over
    the plant's affine map (minimum total variation of the command, |M_cmd| <= M_max)."""
    aff = crane_env.torque_drive_plant(p, dt).affine
    x0 = dynamics.initial_state(p)
    S = np.zeros((8, 9))  # alpha-beta, beta-phi, phi-psi, the four rates, M
    S[0, :2] = S[1, 1:3] = S[2, 2:4] = (1.0, -1.0)
    S[3:7, 4:8] = np.eye(4)
    S[7, 8] = 1.0
    w = p.omega_star
    target = np.array([p.M0 / p.c, 0, 0, w, w, w, w, p.M0])
    cols, free, P_ = np.empty((9, K)), np.zeros(9), np.eye(9)
    for j in range(K - 1, -1, -1):  # x_K = Phi^K x0 + sum_j Phi^(K-1-j) (gamma_u u_j + gamma_c)
        cols[:, j] = P_ @ aff.gamma_u
        free += P_ @ aff.gamma_c
        P_ = aff.Phi @ P_
    free += P_ @ x0
    A_eq = np.hstack([S @ cols * p.M_max, np.zeros((8, K))])  # variables v = u / M_max, then |dv|
    b_eq = target - S @ free
    row = np.abs(A_eq).max(axis=1)
    D = np.eye(K) - np.eye(K, k=-1)
    d0 = np.zeros(K)
    d0[0] = p.M0 / p.M_max
    res = linprog(
        np.r_[np.zeros(K), np.ones(K)],
        A_ub=np.block([[D, -np.eye(K)], [-D, -np.eye(K)]]),
        b_ub=np.r_[d0, -d0],
        A_eq=A_eq / row[:, None],
        b_eq=b_eq / row,
        bounds=[(-1, 1)] * K + [(0, None)] * K,
        method="highs",
    )
    return res.x[:K] if res.status == 0 else None


def test_v0_reward_ranks_these_starts_like_the_yardsticks():
    """The v0 reward ranks four start-ups right (it fails elsewhere: ``docs/alignment.md``; the aligned
    reward's tests: ``tests/test_reward_aligned.py``)."""

    def episode(actions):
        env = SlewCraneEnv(reward="v0")
        env.reset()
        rewards, info = run(env, actions, 400)
        return rewards.sum(), info["yardsticks"]

    fast, slow = zero_residual_plan(P, 80), zero_residual_plan(P, 160)  # usable after ~4 s / ~8 s
    assert fast is not None and slow is not None
    direct = crane_env.simulate_direct_start(P, 20.0, 1e-3)
    direct_cmds = direct.M[::50][:400] / P.M_max  # the direct start's torque, resampled every 50 ms
    chatter = np.where(np.arange(400) % 2, 1.0, -1.0) * 0.5 + HOLD
    (R_fast, y_fast), (R_slow, y_slow) = episode(fast), episode(slow)
    (R_direct, y_direct), (R_hold, y_hold), (R_chatter, _) = (
        episode(direct_cmds),
        episode([]),
        episode(chatter),
    )
    assert y_fast["time_to_usable"] < y_slow["time_to_usable"] <= 8.0  # the yardsticks' ranking
    assert y_direct["time_to_usable"] == math.inf and y_direct["residual_d_p"] > 0.5
    assert y_hold["t95"] == math.inf  # (info: never reached is inf)
    assert R_fast > R_slow > R_direct > R_hold > R_chatter
    assert R_slow - R_direct > 50  # clearly better (per-step rewards are in [0, 1])


# --------------------------------------------------------------------------- render
def test_rgb_array_shows_the_sway():
    env = SlewCraneEnv(render_mode="rgb_array")
    env.reset()
    rest = env.render()
    assert rest.shape == (400, 600, 3) and rest.dtype == np.uint8
    run(env, [1.0] * 40)
    moving = env.render()
    assert (moving != rest).any(axis=2).mean() > 0.01


def test_render_without_mode_warns_and_human_is_inert_headless():
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        pytest.skip("a display is available: human mode would open a window")
    env = SlewCraneEnv()
    env.reset()
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    human = SlewCraneEnv(render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        human.reset()
        human.step(act(0.2))
        assert human.render() is None
        human.close()
