"""agents.kickstart: DAgger imitation of a classical teacher before RL, and its hyperparameter."""

from __future__ import annotations

import numpy as np
import pytest

from agents import rl
from agents.kickstart import DEFAULTS, kick_config


@pytest.mark.parametrize(
    "value, match",
    [
        ({"teacher": "optimal"}, "feedback"),
        ({"teacher": "nobody"}, "feedback"),
        ({"iterations": 0}, "iterations"),
        ({"episodes": 2.5}, "episodes"),
        ({"learning_rate": -1.0}, "learning rates"),
        ({"noise": float("inf")}, "noise"),
        ({"steps": 3}, "unknown"),
        ({"teacher_kwargs": 3}, "teacher_kwargs"),
        ("tracking", "mapping"),
    ],
)
def test_bad_kickstart_config_raises(value, match):
    with pytest.raises(ValueError, match=match):
        kick_config(value)


def test_kickstart_config_defaults_and_off():
    assert kick_config(None) is None and kick_config(False) is None
    assert kick_config(True) == {**DEFAULTS, "teacher_kwargs": {}}
    assert kick_config({"teacher": "lqr"})["teacher"] == "lqr"


def test_kickstarted_policy_imitates_the_teacher(tmp_path):
    """A small kickstart: the fresh PPO policy's start comes close to the teacher's (tracking the
    swing-limited LP plan), far from the motionless policy it starts as; the run records it."""
    from agents.baselines import make_baseline
    from agents.evaluation import evaluate_controller
    from agents.policy import load_policy

    kick = {
        "iterations": 3,
        "episodes": 16,
        "epochs": 20,
        "value_epochs": 5,
        "teacher_kwargs": {"limits": {"command": 0.96, "offset": 1.2, "elastic": 2.0e5}},
    }
    cfg = rl.TrainConfig(
        algo="ppo",
        n_timesteps=64,
        n_envs=2,
        eval_freq=0,
        save_freq=0,
        out=tmp_path / "run",
        hyperparams={
            "n_steps": 32,
            "batch_size": 64,
            "n_epochs": 1,
            "learning_rate": 1e-9,
            "kickstart": kick,
        },
        final_evaluation=False,
    )
    rl.train(cfg)
    report = (tmp_path / "run" / "kickstart.yml").read_text()
    assert "imitation_mse" in report and "value_mse" in report
    policy = load_policy(tmp_path / "run" / "model.zip")
    teacher = make_baseline("tracking", limits=kick["teacher_kwargs"]["limits"])
    ro_s, y_s = evaluate_controller(policy, horizon=20.0)
    ro_t, y_t = evaluate_controller(teacher, horizon=20.0)
    assert y_s["time_to_usable"] is not None and y_s["time_to_usable"] < y_t["time_to_usable"] + 2.5
    k = ro_s.t <= 3.0
    assert np.sqrt(np.mean((ro_s.M[k] - ro_t.M[k]) ** 2)) < 0.1 * 1.9e5
