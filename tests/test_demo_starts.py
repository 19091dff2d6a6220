"""agents.demo_starts: demonstration start states, the reset wrapper, its hyperparameter."""

from __future__ import annotations

import numpy as np
import pytest

from agents import rl
from agents.demo_starts import DemoStarts, demo_config, demo_states
from crane_env import DEFAULT_PARAMS as P
from crane_env import dynamics
from crane_env.env import SlewCraneEnv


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


def test_wrapper_resets_the_given_share_of_episodes_to_demo_states():
    states = demo_states("SlewCrane-v0", None, "optimal")
    rest = dynamics.initial_state(P, "torque")
    env = DemoStarts(SlewCraneEnv(), states, fraction=0.5)
    starts = []
    env.reset(seed=3)
    starts.append(env.unwrapped.state)
    for _ in range(199):
        env.reset()
        starts.append(env.unwrapped.state)
    starts = np.array(starts)
    from_rest = np.all(starts == rest, axis=1)
    assert 70 <= from_rest.sum() <= 130
    # every other start is one of the demo states
    dist = np.abs(starts[~from_rest, None, :] - states[None]).max(axis=2).min(axis=1)
    assert dist.max() == 0.0
    # seeded: the same starts again
    again = DemoStarts(SlewCraneEnv(), states, fraction=0.5)
    again.reset(seed=3)
    np.testing.assert_array_equal(again.unwrapped.state, starts[0])
    # fraction 0: always rest; explicit options pass through
    never = DemoStarts(SlewCraneEnv(), states, fraction=0.0)
    never.reset(seed=0, options={"m": 2500.0})
    assert never.unwrapped.params.m == 2500.0
    np.testing.assert_array_equal(never.unwrapped.state, dynamics.initial_state(never.unwrapped.params, "torque"))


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
    assert demo_config(True) == {"teacher": "optimal", "fraction": 0.5, "teacher_kwargs": {}}
    assert demo_config({"teacher": "lqr", "fraction": 1}) == {"teacher": "lqr", "fraction": 1.0, "teacher_kwargs": {}}


def test_training_envs_with_demo_starts():
    venv = rl.make_vec_env("SlewCrane-v0", 4, "dummy", seed=0, demo_starts={"fraction": 1.0})
    venv.reset()
    states = np.array([e.unwrapped.state for e in venv.envs])
    demo = demo_states("SlewCrane-v0", None, "optimal")
    assert all(np.abs(demo - s).max(axis=1).min() == 0.0 for s in states)
    venv.close()
