"""SlewCraneVectorEnv and SlewCraneSB3VecEnv: equal to the single env, Gymnasium/SB3 autoreset conventions."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from crane_env import DEFAULT_PARAMS, metrics, task
from crane_env.env import SlewCraneEnv
from crane_env.vector_env import SlewCraneVectorEnv

P = DEFAULT_PARAMS


def actions_for(rng, n: int) -> np.ndarray:
    return rng.uniform(-1.2, 1.2, (n, 1)).astype(np.float32)  # some out of range: clipped alike


def compare(vec_out, singles_out, i):
    (obs, r, term, trunc, info), (o1, r1, te1, tr1, in1) = vec_out, singles_out
    np.testing.assert_allclose(obs[i], o1, rtol=2e-6, atol=2e-7)
    assert r[i] == pytest.approx(r1, rel=1e-12, abs=1e-10)  # (potentials of hundreds of s cancel)
    assert term[i] == te1 and trunc[i] == tr1
    for k in ("d_g", "d_p", "M", "Mc", "crane_speed", "time"):
        assert info[k][i] == pytest.approx(in1[k], rel=1e-10, abs=1e-12)


def test_make_vec_uses_the_native_vector_env():
    envs = gym.make_vec("SlewCrane-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, SlewCraneVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.num_envs == 3 and envs.unwrapped.max_episode_steps == 400
    assert envs.observation_space.shape == (3, task.OBS_DIM) and envs.action_space.shape == (3, 1)
    assert envs.single_observation_space == gym.make("SlewCrane-v0").observation_space
    obs, info = envs.reset(seed=0)
    assert obs in envs.observation_space and set(info) >= {"d_g", "_d_g", "time", "_time"}
    random = gym.make_vec("SlewCraneRandom-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert random.unwrapped.config.randomize


def test_next_step_autoreset_trajectories_equal_single_envs():
    n, steps = 4, 50
    vec = SlewCraneVectorEnv(n, episode_seconds=1.0)  # 20-step episodes: two autoresets
    singles = [SlewCraneEnv(episode_seconds=1.0) for _ in range(n)]
    obs, _ = vec.reset(seed=0)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=0)[0])
    rng = np.random.default_rng(0)
    pending = [False] * n
    for _ in range(steps):
        a = actions_for(rng, n)
        out = vec.step(a)
        for i, env in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step resets env i and ignores its action
                o1, _in1 = env.reset()
                np.testing.assert_array_equal(out[0][i], o1)
                assert out[1][i] == 0.0 and not out[2][i] and not out[3][i]
                pending[i] = False
                continue
            res = env.step(a[i])
            compare(out, res, i)
            pending[i] = res[2] or res[3]
        np.testing.assert_allclose(vec.states, [e.state for e in singles], rtol=1e-11, atol=1e-13)


def test_randomised_vector_env_equals_single_envs_with_its_parameters():
    n = 3
    vec = SlewCraneVectorEnv(n, randomize=True, episode_seconds=2.0)
    vec.reset(seed=11)
    params = vec.params
    assert len(set(params)) == n  # drawn per env
    singles = [SlewCraneEnv(params=p, episode_seconds=2.0) for p in params]
    for env in singles:
        env.reset()
    rng = np.random.default_rng(1)
    for _ in range(40):  # one episode: all envs truncate together at step 40
        a = actions_for(rng, n)
        out = vec.step(a)
        for i, env in enumerate(singles):
            compare(out, env.step(a[i]), i)
    assert out[3].all()
    vec.step(actions_for(rng, n))  # the autoreset draws new parameters
    assert all(p != q for p, q in zip(vec.params, params, strict=True))


def test_same_step_autoreset_final_obs_info_and_yardsticks():
    n = 2
    vec = SlewCraneVectorEnv(n, episode_seconds=1.0, autoreset_mode="SameStep", episode_yardsticks=True)
    single = SlewCraneEnv(episode_seconds=1.0)
    obs0, _ = vec.reset()
    single.reset()
    a = np.full((n, 1), 0.6, np.float32)
    for _k in range(20):
        obs, _r, _term, trunc, info = vec.step(a)
        o1, _r1, _, tr1, in1 = single.step(a[0])
    assert trunc.all() and tr1
    np.testing.assert_array_equal(obs, np.broadcast_to(obs0[0], obs.shape))  # already the next episode's
    np.testing.assert_allclose(info["final_obs"][0], o1, rtol=2e-6, atol=2e-7)
    assert info["_final_obs"].all() and info["_final_info"].all()
    final = info["final_info"]
    assert final["time"][0] == pytest.approx(1.0) and info["time"][0] == 0.0
    for name, value in in1["yardsticks"].items():
        got = final["yardsticks"][name][0]
        assert got == pytest.approx(value, rel=1e-9, abs=1e-12, nan_ok=True)
    assert final["yardsticks"]["_t95"].all()
    np.testing.assert_allclose(vec.states[0], SlewCraneEnv().state)


def test_episode_yardsticks_of_early_and_late_terminations():
    p = P.replace(rho=35.0, l1=6.0, l=3.0)
    vec = SlewCraneVectorEnv(2, params=[p, P], episode_seconds=8.0, episode_yardsticks=True)
    vec.reset()
    w = p.natural_frequencies[1]
    ended = {}
    for k in range(160):
        pump = 1.0 if np.sin(w * 0.05 * k) > 0 else -1.0
        _, _, term, trunc, info = vec.step(np.array([[pump], [0.3]], np.float32))
        for i in np.flatnonzero(term | trunc):
            ended.setdefault(
                i, (k, bool(term[i]), {m: info["yardsticks"][m][i] for m in metrics.METRIC_UNITS})
            )
    assert ended[0][1] and ended[0][0] < 159  # env 0 hits the sway limit, env 1 runs to the end
    assert not ended[1][1] and ended[1][0] == 159
    single = SlewCraneEnv(params=p, episode_seconds=8.0)
    single.reset()
    for k in range(ended[0][0] + 1):
        _, _, term, _, info = single.step(np.array([1.0 if np.sin(w * 0.05 * k) > 0 else -1.0]))
    assert term
    for name, value in info["yardsticks"].items():
        got = ended[0][2][name]
        assert got == pytest.approx(value, rel=1e-9, abs=1e-12, nan_ok=True)


@pytest.mark.parametrize(
    "weights",
    [
        # three log terms, z_c, bonuses
        {"w_offset": 0.3, "w_elastic": 0.1, "bonus_speed": 0.25, "bonus_still": 0.25},
        # one log of powers
        {"w_speed_log": 0.3, "w_oscillation": 0.6, "w_offset": 0.3, "w_oscillation_lin": 0.0},
        # no log term
        {"w_speed_log": 0.0, "w_oscillation": 0.0, "w_torque_rate": 0.0, "bonus_usable": 0.0},
        # a cube, z_c's block
        {"w_oscillation": 1.5, "w_elastic": 0.2, "bonus_speed": 0.5, "bonus_usable": 0.0},
        # a 4th power
        {"w_oscillation": 2.0, "w_speed_lin": 0.0, "w_oscillation_lin": 0.0, "bonus_still": 0.3},
        # the torque reserve
        {"w_torque_reserve": 1.0, "torque_reserve": 0.9, "bonus_usable": 3.0, "cost_cap": 2.0},
    ],
)
def test_other_reward_weights_batched_vector_and_single_env_agree(weights):
    cfg = task.RewardConfig(**weights)
    rng = np.random.default_rng(4)
    y = rng.normal(size=(3000, task.N_OUT)) * 2
    y[::3] *= 0.05  # in the band too
    y[::11, task.O_ZC] = 30.0
    m_prev = rng.uniform(-1, 1, 3000)
    scalar = [task.reward(list(row), mp, cfg) for row, mp in zip(y, m_prev, strict=True)]
    np.testing.assert_allclose(task.reward_from_outputs(y, m_prev, cfg), scalar, rtol=0, atol=1e-14)
    n = 3
    vec = SlewCraneVectorEnv(n, episode_seconds=1.0, reward_config=weights)
    singles = [SlewCraneEnv(episode_seconds=1.0, reward_config=weights) for _ in range(n)]
    vec.reset(seed=0)
    for env in singles:
        env.reset(seed=0)
    for _ in range(20):
        a = actions_for(rng, n)
        out = vec.step(a)
        for i, env in enumerate(singles):
            compare(out, env.step(a[i]), i)
    np.testing.assert_allclose(vec.states, [e.state for e in singles], rtol=1e-11, atol=1e-13)


def test_step_map_in_observation_coordinates():
    """The vector env's state ``s = (beta, outputs 0-7)``: its map gives the next ``beta`` and outputs
    (the oscillation rows rotated: the same norm), its state map gives ``x`` back."""
    from crane_env.core.rows import _OSC_RANK
    from crane_env.core.rows import step_map as _step_map

    for p in (P, P.replace(m=3000.0, l=3.0, rho=15.0, c=0.8 * P.c)):
        maps = task.task_maps(p, p.omega_star, 0.05, 10)
        G, Pm = _step_map(maps)
        rng = np.random.default_rng(2)
        x = rng.normal(size=(50, 9)) * [1, 3, 1, 1, 0.1, 0.2, 0.1, 0.1, 1e5]
        u = rng.uniform(-1, 1, 50)
        s = np.column_stack([x[:, 1], task.outputs(x, p, p.omega_star)[:, : task.N_LINEAR]])
        np.testing.assert_allclose(s @ Pm[:, :9].T + Pm[:, 9], x, rtol=1e-12, atol=1e-9)
        want = np.column_stack([x, u * p.M_max, np.ones(50)]) @ maps.G.T  # (x_next, outputs)
        got = np.column_stack([u, np.ones(50), s]) @ G.T  # (beta_next, outputs, rotated)
        osc = slice(1 + task.O_OSC, 1 + task.O_OSC + task.N_OSC)
        keep = [0, *range(1, 1 + task.O_OSC), *range(osc.stop, G.shape[0])]
        same = [
            1,
            *range(9, 9 + task.O_OSC),
            *range(8 + osc.stop, 9 + task.N_OUT),
        ]  # beta, outputs but the oscillation's
        np.testing.assert_allclose(got[:, keep], want[:, same], rtol=1e-9, atol=1e-7)
        norm = np.linalg.norm(want[:, 8 + osc.start : 8 + osc.stop], axis=1)
        np.testing.assert_allclose(np.linalg.norm(got[:, osc], axis=1), norm, rtol=1e-9)
        assert not G[osc][_OSC_RANK:].any() and G[:, 2].tolist() == [1.0] + [0.0] * (G.shape[0] - 1)


def test_non_finite_state_terminates_with_a_valid_observation_and_restarts():
    vec = SlewCraneVectorEnv(3)
    obs0, _ = vec.reset()
    vec._W[vec._cur][4, 1] = np.nan  # env 1's motor speed error (white box: unreachable, valid parameters)
    a = np.full((3, 1), 0.5, np.float32)
    obs, r, term, _trunc, info = vec.step(a)
    assert term.tolist() == [False, True, False] and info["non_finite"].tolist() == [False, True, False]
    # the aligned reward: an early end costs the rest of the horizon outside the band, never usable
    assert (
        r[1] == pytest.approx(-0.05 * 399 - 20.0 + vec._accounts.account.lowest(vec._accounts.carry[4][1]))
        and not obs[1].any()
    )
    assert not info["sway_limit"].any() and np.isfinite(r).all()
    assert obs in vec.observation_space
    obs, r, term, _trunc, info = vec.step(a)  # NEXT_STEP: env 1 restarts, the others go on
    np.testing.assert_array_equal(obs[1], obs0[1])
    assert r[1] == 0.0 and not term.any() and not info["non_finite"].any()
    np.testing.assert_allclose(vec.states[1], SlewCraneEnv().state)


def test_reset_options_apply_to_all_envs_and_autoresets_restore_the_configuration():
    vec = SlewCraneVectorEnv(3, episode_seconds=0.5)
    vec.reset(options={"m": 3000.0})
    assert all(p.m == 3000.0 for p in vec.params)
    a = np.zeros((3, 1), np.float32)
    for _ in range(11):  # 10 steps, then the autoreset
        vec.step(a)
    assert all(p == P for p in vec.params)
    with pytest.raises(ValueError, match="unknown reset option"):
        vec.reset(options={"mass": 1.0})
    with pytest.raises(ValueError, match=r"CraneParams\.l"):
        vec.reset(options={"l": 0.0})


@pytest.mark.parametrize(
    "actions, match",
    [
        (np.zeros((3,)), "shape"),
        (np.zeros((2, 1)), "shape"),
        (np.array([[0.0], [np.nan], [0.0]]), "finite"),
        (np.array([[0.0], [np.inf], [0.0]], np.float32), "finite"),
        (np.array([[0.0], [0.0], [-np.inf]], ">f8"), "finite"),
        ("x", "actions"),
    ],
)
def test_bad_actions_raise(actions, match):
    vec = SlewCraneVectorEnv(3)
    vec.reset()
    with pytest.raises(ValueError, match=match):
        vec.step(actions)


@pytest.mark.parametrize(
    "actions",
    [
        np.array([[2.0], [-0.25], [-7.0]], np.float32),
        np.array([[2.0], [-0.25], [-7.0]], np.float16),
        np.array([[2.0], [-0.25], [-7.0]], ">f8"),
        np.array([[9.0, 2.0], [9.0, -0.25], [9.0, -7.0]])[:, 1:],  # (a strided column)
        [[2], [-0.25], [-7]],
    ],
)
def test_actions_of_any_real_type_are_clipped_alike(actions):
    vec = SlewCraneVectorEnv(3)
    vec.reset(seed=0)
    ref = SlewCraneVectorEnv(3)
    ref.reset(seed=0)
    got, want = vec.step(actions), ref.step(np.array([[1.0], [-0.25], [-1.0]]))
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"num_envs": 0}, "num_envs"),
        ({"params": [P]}, "params"),
        ({"render_mode": "human"}, "render_mode"),
        ({"record_substeps": True}, "record_substeps"),
        ({"autoreset_mode": "Disabled"}, "autoreset_mode"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"dt": -1.0}, "dt"),
    ],
)
def test_bad_constructor_arguments_raise(kwargs, match):
    kwargs = {"num_envs": 2, **kwargs}
    with pytest.raises(ValueError, match=match):
        SlewCraneVectorEnv(**kwargs)


def test_inconsistent_episode_length_warns():
    with pytest.warns(UserWarning, match="max_episode_steps"):
        envs = gym.make_vec(
            "SlewCrane-v1", num_envs=2, vectorization_mode="vector_entry_point", episode_seconds=40
        )
    assert envs.unwrapped.max_episode_steps == 400
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        envs = gym.make_vec(
            "SlewCrane-v1",
            num_envs=2,
            vectorization_mode="vector_entry_point",
            episode_seconds=40,
            max_episode_steps=800,
        )
    assert envs.unwrapped.max_episode_steps == 800


def test_gymnasium_vector_wrappers_and_render():
    from gymnasium.wrappers.vector import DictInfoToList, RecordEpisodeStatistics

    base = gym.make_vec(
        "SlewCrane-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        episode_seconds=0.5,
        max_episode_steps=10,
    )
    envs = DictInfoToList(RecordEpisodeStatistics(base))
    envs.reset(seed=0)
    for _ in range(10):
        _, _, _, trunc, infos = envs.step(np.zeros((2, 1), np.float32))
    assert trunc.all() and infos[0]["time"] == pytest.approx(0.5) and "episode" in infos[0]
    frames = SlewCraneVectorEnv(2, render_mode="rgb_array").render()
    assert len(frames) == 2 and frames[0].shape == (400, 600, 3)


# --------------------------------------------------------------------------- Stable-Baselines3
def test_sb3_vecenv_same_step_autoreset():
    from stable_baselines3.common.vec_env import VecEnv

    from crane_env.vector_env import SlewCraneSB3VecEnv

    venv = SlewCraneSB3VecEnv(2, seed=3, episode_seconds=0.5, episode_yardsticks=True)
    assert isinstance(venv, VecEnv) and venv.num_envs == 2
    single = SlewCraneEnv(episode_seconds=0.5)
    obs = venv.reset()
    np.testing.assert_array_equal(obs[0], single.reset()[0])
    assert venv.reset_infos[0]["time"] == 0.0
    for _k in range(10):
        obs, rewards, dones, infos = venv.step(np.full((2, 1), 0.5, np.float32))
        o1, r1, _, tr1, in1 = single.step(np.array([0.5]))
        assert rewards.dtype == np.float32 and rewards[0] == pytest.approx(r1, abs=1e-6)
        assert dones[0] == tr1 and infos[0]["TimeLimit.truncated"] == tr1
        assert infos[0]["time"] == pytest.approx(in1["time"])
    np.testing.assert_allclose(infos[0]["terminal_observation"], o1, rtol=2e-6, atol=2e-7)
    np.testing.assert_array_equal(obs[0], single.reset()[0])  # the next episode's first observation
    assert infos[0]["yardsticks"] == pytest.approx(in1["yardsticks"], nan_ok=True)
    assert all(type(v) is float for v in infos[0]["yardsticks"].values())  # numeric, as the single env's
    assert venv.reset_infos[0]["time"] == 0.0
    assert venv.get_attr("render_mode") == [None, None] and venv.env_is_wrapped(object) == [False, False]
    assert venv.get_attr("params", indices=[1]) == [P]
    rollouts = venv.env_method("episode_rollout", 0, indices=[0, 1])
    assert len(rollouts) == 2 and len(rollouts[0].t) == 1  # the new episode's first sample


def test_sb3_seeding_and_options():
    from crane_env.vector_env import SlewCraneSB3VecEnv

    a = SlewCraneSB3VecEnv(3, seed=5, randomize=True)
    b = SlewCraneSB3VecEnv(3, seed=5, randomize=True)
    a.reset(), b.reset()
    assert a.get_attr("params") == b.get_attr("params")
    a.set_options({"m": 1234.0})
    a.reset()
    assert all(p.m == 1234.0 for p in a.get_attr("params"))
    a.set_options([{"m": 1.0}, {}, {}])
    with pytest.raises(ValueError, match="options"):
        a.reset()


def test_sb3_ppo_trains_on_the_native_vecenv():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from crane_env.vector_env import SlewCraneSB3VecEnv

    venv = VecNormalize(VecMonitor(SlewCraneSB3VecEnv(4, seed=0, episode_seconds=1.0)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert len(model.ep_info_buffer) >= 4  # episodes ended and were monitored
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 1)


@pytest.mark.parametrize(
    "env_id, kwargs",
    [("SlewCrane-v0", {}), ("SlewCraneMove-v1", {"target_angle": 60.0}), ("SlewCraneManual-v0", {})],
)
def test_many_envs_compiled_on_rows_equal_the_compiled_loop(env_id, kwargs, monkeypatch):
    """More envs than core.program.Rows.LOOP_MAX: the step's definitions compiled on rows give what the
    compiled loop env by env gives (rewards to a rounding; observations and ends exactly: the
    observation is on rows either way), autoresets included."""
    from crane_env.core.program import Rows

    n = Rows.LOOP_MAX + 2
    actions = np.random.default_rng(0).uniform(-1, 1, (500, n, 1)).astype(np.float32)
    runs = []
    for loop_max in (Rows.LOOP_MAX, 10 * n):  # (compiled on rows; env by env)
        monkeypatch.setattr(Rows, "LOOP_MAX", loop_max)
        vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
        assert vec.unwrapped._rows.loop == (loop_max > n)
        obs, _ = vec.reset(seed=3)
        run = [obs]
        for a in actions:
            obs, r, te, tr, _ = vec.step(a)
            run += [obs, r, te, tr]
        runs.append(run)
    for x, y in zip(*runs, strict=True):
        if x.dtype == np.float64:  # (the rewards)
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12)
        else:
            np.testing.assert_array_equal(x, y)
