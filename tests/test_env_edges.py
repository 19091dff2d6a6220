"""Arguments and reset options that were accepted without a word, or raised a raw error (issue 23):
each is now a ValueError naming the problem."""

from __future__ import annotations

import gymnasium as gym
import pytest

import crane_env  # noqa: F401  (registers the envs)
from crane_env import DEFAULT_PARAMS as P
from crane_env.env import SlewCraneEnv
from crane_env.vector_env import SlewCraneVectorEnv


@pytest.mark.parametrize(
    "make", [lambda kw: gym.make("SlewCrane-v0", **kw), lambda kw: SlewCraneVectorEnv(2, **kw)]
)
def test_a_tiny_dt_is_refused_by_the_episode_length_not_an_overflow(make):
    with pytest.raises(ValueError, match="control steps; an episode has at most"):
        make({"dt": 5e-324})


def test_a_target_speed_past_the_drive_range_is_refused():
    env = SlewCraneEnv()
    with pytest.raises(ValueError, match="target_speed must be at most 2 omega0"):
        env.reset(options={"target_speed": 1e9})
    with pytest.raises(ValueError, match="target_speed must be at most"):
        SlewCraneEnv(target_speed=1.0)
    env.reset(options={"target_speed": 0.5 * P.omega_star})  # (a slower start-up is fine)


@pytest.mark.parametrize(
    ("state", "match"),
    [
        ([1e300] * 9, "speed_error would be .*past the observation's bound"),
        ([P.M0 / P.c, 0, -0.3, -0.3, 0, 0, 0, 0, P.M0], "gripper_rope would be|gripper rope angle"),
    ],
)
def test_an_initial_state_the_observation_cannot_hold_is_refused(state, match):
    with pytest.raises(ValueError, match=r"options\['initial_state'\]: its " + match):
        SlewCraneEnv().reset(options={"initial_state": state})


def test_a_target_angle_as_a_string_is_refused():
    with pytest.raises(ValueError, match="target_angle must be a number of degrees"):
        gym.make("SlewCraneMove-v0", target_angle="90")
    with pytest.raises(ValueError, match="must be a number of degrees"):
        gym.make("SlewCraneMove-v0").reset(options={"target_angle": "90"})


@pytest.mark.parametrize(("field", "value"), [("rho", 1e200), ("m", 1e306)])
def test_parameters_whose_model_overflows_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=r"CraneParams give no finite model: .* overflow"):
        P.replace(**{field: value})
