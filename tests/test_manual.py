"""Manual mode (spec §10, ``crane_env/tasks/manual.py``): the operator's profile, the segments' limits,
the aligned reward per segment, the checkers, the single env against the vector env."""

from __future__ import annotations

import itertools
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import crane_env  # noqa: F401 (registers the envs)
from crane_env import DEFAULT_PARAMS, SlewCraneEnv, SlewCraneVectorEnv
from crane_env.limit import episode_limit, lp_plan, segment_limit
from crane_env.tasks.manual import ManualTask, Profile, draw_profile, profile_value

P = DEFAULT_PARAMS
HOLD = P.M0 / P.M_max
IDS = ("SlewCraneManual-v0", "SlewCraneManualRandom-v0", "SlewCraneManualInformed-v0")
NOMINAL_PROFILE = [(10.0, 1.0), (9.0, 0.5), (12.0, 0.0), (8.0, 0.75), (11.0, 0.25)]


def lp_commands(profile: Profile, w: float = P.omega_star) -> list[float]:
    """Each segment's LP plan (spec §10: the start-up's or the stop's to the speed step) then ``M0``,
    as actions: the limit played open loop on the nominal plant."""
    out: list[float] = []
    for (a, b), n in zip(profile.transitions(), profile.steps, strict=True):
        step = b - a
        plan = lp_plan(P, abs(step) * w, task="start" if step > 0 else "stop")
        c = [*plan.commands.tolist(), *([P.M0] * n)][:n]
        out += [u / P.M_max for u in c]
    return out


def run(env, actions) -> tuple[float, dict, bool]:
    total, k = 0.0, 0
    while True:
        a = actions[k] if k < len(actions) else HOLD
        _, r, terminated, truncated, info = env.step(np.array([a], np.float32))
        total += float(r)
        k += 1
        if terminated or truncated:
            return total, info, terminated


# ---------------------------------------------------------------------- the profile
def test_profiles_are_reproducible_from_the_seed_whole_and_never_repeat_a_level():
    for seed in range(40):
        a = draw_profile(np.random.default_rng(seed), 0.05)
        b = draw_profile(np.random.default_rng(seed), 0.05)
        assert a == b and len(a.steps) == 5
        assert all(8.0 - 0.025 <= n * 0.05 <= 15.0 + 0.025 for n in a.steps)  # whole control steps
        levels = (0.0, *a.levels)
        assert all(x != y for x, y in itertools.pairwise(levels))  # the first is not rest's 0
        assert set(a.levels) <= {0.0, 0.25, 0.5, 0.75, 1.0}
        assert 40.0 - 0.125 <= a.seconds <= 75.0 + 0.125
    env = gym.make("SlewCraneManual-v0")
    env.reset(seed=7)
    first = env.unwrapped.course
    env.reset(seed=7)
    assert env.unwrapped.course == first
    env.reset(seed=8)
    assert env.unwrapped.course != first


def test_a_given_profile_is_followed_and_ends_the_episode():
    env = gym.make("SlewCraneManual-v0")
    obs, _ = env.reset(seed=0, options={"profile": [(6.0, 0.5), (5.0, 1.0)]})
    assert obs[11] == 0.5 and obs[12] == pytest.approx(-0.5)
    seen, k = [], 0
    while True:
        obs, _, terminated, truncated, _ = env.step(np.array([HOLD], np.float32))
        k += 1
        seen.append(float(obs[11]))
        if terminated or truncated:
            break
    assert truncated and not terminated and k == 220  # (6 + 5 s) / 50 ms: the profile's end
    assert seen[:119] == [0.5] * 119 and seen[119:219] == [1.0] * 100  # from step 120 (6 s) on: 1.0
    fixed = gym.make("SlewCraneManual-v0", profile=[(5.0, 0.25), (5.0, 0.0)])
    fixed.reset(seed=1)
    assert fixed.unwrapped.course.pairs() == [(5.0, 0.25), (5.0, 0.0)]


@pytest.mark.parametrize(
    "profile, says",
    [
        ([(4.0, 0.5)], "at least 5 s"),
        ([(6.0, 1.5)], "level must be in"),
        ([(6.0, 0.0)], "repeats the start"),
        ([(6.0, 0.5), (6.0, 0.5)], "repeats the one before"),
        ([], "non-empty list"),
        ("fast", "non-empty list"),
        ([(6.0, float("nan"))], "level must be in"),
        ([(100.0, 0.5)], "longer than episode_seconds"),
    ],
)
def test_a_bad_profile_is_refused_with_a_message_naming_it(profile, says):
    env = gym.make("SlewCraneManual-v0")
    with pytest.raises(ValueError, match=says):
        env.reset(seed=0, options={"profile": profile})


def test_bad_task_arguments_are_refused():
    with pytest.raises(ValueError, match="n_segments"):
        ManualTask(n_segments=0)
    with pytest.raises(ValueError, match="duration_range"):
        ManualTask(duration_range=(3.0, 9.0))
    with pytest.raises(ValueError, match="levels"):
        ManualTask(levels=(0.0,))
    with pytest.raises(ValueError, match="profile"):
        gym.make("SlewCraneManual-v0", profile=[(6.0, 2.0)])


# ---------------------------------------------------------------------- the limits
def test_segment_limits_are_the_start_ups_and_the_stops():
    assert segment_limit(P, 0.0, 1.0) == episode_limit(P, "start") == pytest.approx(3.95)
    assert segment_limit(P, 1.0, 0.0) == episode_limit(P, "stop")
    limits = [
        segment_limit(P, a, b) for a in (0, 0.25, 0.5, 0.75, 1) for b in (0, 0.25, 0.5, 0.75, 1) if a != b
    ]
    assert 2.9 <= min(limits) and max(limits) <= 4.0  # spec §10: 3.0-4.0 s on the nominal plant
    assert segment_limit(P, 0.25, 0.75) == segment_limit(P, 0.0, 0.5)  # linear: only the step counts


# ---------------------------------------------------------------------- the reward
def test_the_limit_played_per_segment_returns_minus_its_settle_times_and_every_segment_settles():
    env = gym.make("SlewCraneManual-v0")
    env.reset(seed=0, options={"profile": NOMINAL_PROFILE})
    u = env.unwrapped
    profile = u.course
    total, info, terminated = run(env, lp_commands(profile))
    assert not terminated
    segments = u.task.for_episode(profile).segments(u.rollout(), P, P.omega_star, 0.0)
    settle = [s["settle_time_s"] for s in segments]
    assert all(math.isfinite(s) for s in settle)
    assert total == pytest.approx(-sum(settle), abs=1e-9)
    ys = info["yardsticks"]
    assert ys["settled_fraction"] == 1.0 and ys["residual_sway"] < 1e-6
    limits = [segment_limit(P, a, b) for a, b in profile.transitions()]
    assert info["limit_s"] == pytest.approx(sum(limits))
    assert (
        0.9 < info["settle_ratio_median"] <= 1.0 and info["ratio"] <= 1.0
    )  # (usable a little before the plan's end)


def test_a_segment_never_settled_costs_more_than_any_settled_one():
    env = gym.make("SlewCraneManual-v0")
    env.reset(seed=0, options={"profile": NOMINAL_PROFILE})
    profile = env.unwrapped.course
    good, _, _ = run(env, lp_commands(profile))
    hold_first = [HOLD] * profile.steps[0] + lp_commands(profile)[
        profile.steps[0] :
    ]  # segment 1 never reached
    env.reset(seed=0, options={"profile": NOMINAL_PROFILE})
    bad, info, _ = run(env, hold_first)
    assert info["yardsticks"]["settled_fraction"] < 1.0
    assert bad < good - profile.steps[0] * 0.05  # at least the segment's duration worse


def test_an_episode_cut_short_costs_at_least_staying_outside_to_the_horizon():
    env = gym.make("SlewCraneManual-v0")
    env.reset(seed=0, options={"profile": NOMINAL_PROFILE})
    pump = [1.0 if (k // 58) % 2 == 0 else -1.0 for k in range(2000)]  # half the 5.8 s sway period: pumps it
    total, _, terminated = run(env, pump)
    assert terminated
    seconds = sum(d for d, _ in NOMINAL_PROFILE)
    assert total <= -2 * seconds + 1e-6  # outside the whole horizon, and no segment settled


# ---------------------------------------------------------------------- the shells
@pytest.mark.parametrize("env_id", IDS)
def test_the_checkers_pass_on_every_id(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check(gym.make(env_id))
    assert env.observation_space.shape == ((14,) if "Informed" not in env_id else (19,))


def test_the_single_env_equals_the_vector_env():
    single = SlewCraneEnv(task="manual")
    vec = SlewCraneVectorEnv(2, task="manual", episode_yardsticks=True)
    o_s, _ = single.reset(seed=5)
    o_v, _ = vec.reset(seed=5)
    np.testing.assert_allclose(o_s, o_v[0])
    rng = np.random.default_rng(0)
    for _ in range(2000):
        a = (HOLD + 0.02 * rng.normal(size=(2, 1))).astype(np.float32)
        o_v, r_v, t_v, tr_v, i_v = vec.step(a)
        o_s, r_s, t_s, tr_s, i_s = single.step(a[0])
        np.testing.assert_allclose(o_s, o_v[0], atol=1e-6)
        assert r_s == pytest.approx(r_v[0], abs=1e-9)
        assert (t_s, tr_s) == (t_v[0], tr_v[0])
        if t_s or tr_s:
            for key in ("settled_fraction", "settle_time_max", "residual_sway"):
                assert i_s["yardsticks"][key] == pytest.approx(i_v["yardsticks"][key][0])
            for key in ("limit_s", "ratio", "settle_ratio_median", "settle_ratio_p90"):
                assert i_s[key] == pytest.approx(i_v[key][0])
            break
    else:
        pytest.fail("the episode did not end")


def test_the_vector_env_ends_each_episode_with_its_own_profile():
    vec = SlewCraneVectorEnv(4, task="manual")
    vec.reset(seed=2)
    lengths = [c.n_steps for c in vec._ep.courses]
    assert len(set(lengths)) > 1
    ended = {}
    for k in range(1, max(lengths) + 1):
        _, _, term, trunc, _ = vec.step(np.full((4, 1), HOLD, np.float32))
        for i in np.flatnonzero(term | trunc):
            ended.setdefault(int(i), k)
    assert ended == dict(enumerate(lengths))


def test_profile_value_accepts_its_own_pairs():
    p = profile_value(NOMINAL_PROFILE, 0.05)
    assert profile_value(p, 0.05) == p and p.n_steps == 1000


def test_the_sb3_vec_env_and_rendering_run_manual_mode():
    from crane_env.vector_env import SlewCraneSB3VecEnv

    venv = SlewCraneSB3VecEnv(2, seed=0, task="manual")
    assert venv.reset().shape == (2, 14)
    lengths = [c.n_steps for c in venv.venv._ep.courses]
    k, dones = 0, np.zeros(2, dtype=bool)
    while not dones.any() and k < 1600:
        _, _, dones, _ = venv.step(np.full((2, 1), HOLD, np.float32))
        k += 1
    assert k == min(lengths) and dones[lengths.index(k)]
    env = gym.make("SlewCraneManual-v0", render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (400, 600, 3)


def test_segment_terminal_ends_the_learners_episode_where_each_segment_is_settled():
    """``segment_terminal`` (agents.rl.envs): the learner's episode ends at each segment's last step
    (the step whose reward settles it), the env runs on with the same observations and rewards, and
    a task without segments is refused by name."""
    from agents.rl.envs import make_vec_env, segment_terminal, set_point_entry

    profile = [(5.0, 0.5), (6.0, 1.0), (5.0, 0.0)]  # 100, 120 and 100 steps
    entry = set_point_entry("SlewCraneManual-v0")
    plain = make_vec_env("SlewCraneManual-v0", 2, seed=3, env_kwargs={"profile": profile})
    cut = segment_terminal(
        make_vec_env("SlewCraneManual-v0", 2, seed=3, env_kwargs={"profile": profile}), entry
    )
    o1, o2 = plain.reset(), cut.reset()
    ends = []
    for k in range(320):
        a = np.full((2, 1), HOLD, dtype=np.float32)
        o1, r1, d1, _ = plain.step(a)
        o2, r2, d2, _ = cut.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        assert (d2 >= d1).all()
        if d2[0]:
            ends.append(k)
    assert ends == [99, 219, 319]  # each segment's last step; the last is the episode's own end
    with pytest.raises(ValueError, match="SlewCrane-v1 has no segments"):
        set_point_entry("SlewCrane-v1")
