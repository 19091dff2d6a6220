"""agents.demo_starts: demonstration start states, the reset wrapper, its hyperparameter."""

from __future__ import annotations

import numpy as np
import pytest

from agents import rl
from agents.demo_starts import demo_config, demo_library, demo_states
from crane_env import DEFAULT_PARAMS as P
from crane_env import dynamics
from crane_env.env import SlewCraneEnv
from crane_env.vector_env import SlewCraneVectorEnv


def test_demo_states_follow_the_teacher_until_it_is_usable():
    states = demo_states("SlewCrane-v0", None, "optimal")
    from agents.baselines.optimal import lp_plan

    plan = lp_plan(P)
    # the LP plan is usable a little before it ends (the band is +-2 % / 5 cm)
    assert 0.8 * plan.steps <= len(states) <= plan.steps
    # the first state is one control period after rest, under the plan's first command
    env = SlewCraneEnv()
    env.reset(seed=0)
    env.step(np.array([plan.commands[0] / P.M_max], dtype=np.float32))
    np.testing.assert_allclose(states[0], env.state, rtol=1e-12, atol=1e-12)
    # the manoeuvre swings the payload out (the regime a policy from rest does not find alone)
    d_p = P.rho * (states[:, 1] - states[:, 3])
    assert np.abs(d_p).max() > 1.0
    # on the random env the states are still the nominal plant's
    np.testing.assert_array_equal(demo_states("SlewCraneRandom-v0", None, "optimal"), states)


def test_envs_start_the_given_share_of_episodes_from_the_start_states():
    states = demo_states("SlewCrane-v0", None, "optimal")
    rest = dynamics.initial_state(P, "torque")
    env = SlewCraneEnv(start_states=states, start_fraction=0.5)
    starts = []
    env.reset(seed=3)
    starts.append(env.state)
    for _ in range(199):
        env.reset()
        starts.append(env.state)
    starts = np.array(starts)
    from_rest = np.all(starts == rest, axis=1)
    assert 70 <= from_rest.sum() <= 130
    dist = np.abs(starts[~from_rest, None, :] - states[None]).max(axis=2).min(axis=1)
    assert dist.max() == 0.0  # every other start is one of the states
    again = SlewCraneEnv(start_states=states, start_fraction=0.5)
    again.reset(seed=3)
    np.testing.assert_array_equal(again.state, starts[0])  # seeded
    # an explicit initial_state wins; fraction 0 always starts at rest
    x = states[7]
    np.testing.assert_array_equal(env.reset(options={"initial_state": x}) and env.state, x)
    never = SlewCraneEnv(start_states=states, start_fraction=0.0)
    never.reset(seed=0)
    np.testing.assert_array_equal(never.state, rest)
    # the native vector env draws per env, at resets and autoresets, and its steps equal the single env's
    vec = SlewCraneVectorEnv(16, start_states=states, start_fraction=0.5, episode_seconds=1.0)
    vec.reset(seed=0)
    for _ in range(2):
        drawn = np.abs(vec.states[:, None, :] - states[None]).max(axis=2).min(axis=1) < 1e-12
        at_rest = np.abs(vec.states - rest).max(axis=1) < 1e-12
        assert np.all(drawn | at_rest) and 2 <= drawn.sum() <= 14
        for _ in range(21):  # 20 steps end the episodes, the next step restarts them
            vec.step(np.full((16, 1), 0.2, dtype=np.float32))
    one = SlewCraneVectorEnv(1, start_states=states[30:31])
    single = SlewCraneEnv(start_states=states[30:31])
    o_v, _ = one.reset(seed=0)
    o_s, _ = single.reset(seed=0)
    np.testing.assert_allclose(o_v[0], o_s, rtol=0, atol=1e-6)
    for a in (0.5, -0.3, 0.9):
        out_v, out_s = (
            one.step(np.array([[a]], dtype=np.float32)),
            single.step(np.array([a], dtype=np.float32)),
        )
        assert out_v[1][0] == pytest.approx(out_s[1], abs=1e-12)
        np.testing.assert_allclose(out_v[0][0], out_s[0], rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"start_states": np.zeros((3, 8))}, "start_states"),
        ({"start_states": [[np.nan] * 9]}, "finite"),
        ({"start_states": np.zeros((0, 9))}, "K >= 1"),
        ({"start_states": np.zeros((1, 9)), "start_fraction": 2.0}, "start_fraction"),
    ],
)
def test_bad_start_states_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SlewCraneEnv(**kwargs)
    with pytest.raises(ValueError, match=match):
        SlewCraneVectorEnv(2, **kwargs)


@pytest.mark.parametrize(
    "value, match",
    [
        ({"teacher": "nobody"}, "teacher"),
        ({"teacher": "direct"}, "teacher"),
        ({"fraction": 1.5}, "fraction"),
        ({"fraction": "half"}, "fraction"),
        ({"share": 0.5}, "unknown"),
        ("optimal", "mapping"),
    ],
)
def test_bad_demo_config_raises(value, match):
    with pytest.raises(ValueError, match=match):
        demo_config(value)


def test_demo_config_defaults_and_off():
    assert demo_config(None) is None and demo_config(False) is None
    assert demo_config(True) == {"teacher": "optimal", "fraction": 0.5, "teacher_kwargs": {}, "plants": 0}
    assert demo_config({"teacher": "lqr", "fraction": 1}) == {
        "teacher": "lqr",
        "fraction": 1.0,
        "teacher_kwargs": {},
        "plants": 0,
    }
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="plants"):
            demo_config({"plants": bad})
    with pytest.raises(ValueError, match="plants"):
        demo_config({"plants": 2, "teacher": "random"})


def test_per_plant_demonstrations_start_episodes_on_their_own_plant():
    """plants > 0: each plant's own LP start; an episode that starts from one of its states runs that plant
    (single and vector env), and the state is where the teacher's start on that plant passes."""
    from crane_env.env import SlewCraneEnv
    from crane_env.vector_env import SlewCraneVectorEnv

    states, plants = demo_library("SlewCraneRandom-v0", None, "optimal", None, plants=2)
    assert len(plants) == len(states) and len(set(plants)) == 2
    assert all(p != plants[0] for p in plants[-3:])  # (the second plant's states come last)
    env = SlewCraneEnv(randomize=True, start_states=states, start_plants=plants)
    venv = SlewCraneVectorEnv(4, randomize=True, start_states=states, start_plants=plants)
    for seed in range(3):
        env.reset(seed=seed)
        i = [k for k, x in enumerate(states) if np.array_equal(x, env.frame_state)]
        assert i and env.params == plants[i[0]]
        venv.reset(seed=seed)
        for j, p in enumerate(venv.params):
            rows = [k for k, x in enumerate(states) if np.allclose(x, venv.states[j], atol=1e-9)]
            assert rows and p == plants[rows[0]]
    with pytest.raises(ValueError, match="start_plants"):
        SlewCraneEnv(start_states=states, start_plants=plants[:-1])


def test_training_envs_with_demo_starts():
    demo = demo_states("SlewCrane-v0", None, "optimal")
    for kind in ("native", "dummy"):
        venv = rl.make_vec_env("SlewCrane-v0", 4, kind, seed=0, demo_starts={"fraction": 1.0})
        venv.reset()
        states = venv.get_attr("states") if kind == "native" else [e.unwrapped.state for e in venv.envs]
        assert all(np.abs(demo - s).max(axis=1).min() < 1e-12 for s in states)
        venv.close()
