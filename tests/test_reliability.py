"""Issue 11: every bad input a clear error, nothing silently wrong, no run lost.

Each test holds one cause fixed: copies of the envs, models without their statistics, resumed
runs, run-folder ownership, hyperparameter and command-line validation, storages, writable
folders, subprocess envs, renders of blown-up states, parameter ranges.
"""

from __future__ import annotations

import copy
import pickle
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import crane_env  # noqa: F401  (registers the envs)
import evaluate
import train
from agents import rl
from crane_env import DEFAULT_PARAMS, SlewCraneEnv, SlewCraneVectorEnv
from tiny_runs import tiny_run


def _same(a, b) -> None:
    for x, y in zip(a[:4], b[:4], strict=True):
        np.testing.assert_array_equal(x, y)


def _copies(env):
    return [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]


# --------------------------------------------------------------------------- copies of the envs
@pytest.mark.parametrize(
    "kwargs", [{}, {"randomize": True}, {"episode_yardsticks": True}, {"autoreset_mode": "SameStep"}]
)
def test_vector_env_copy_and_pickle_continue_exactly_as_the_original(kwargs):
    env = SlewCraneVectorEnv(3, **kwargs)
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.uniform(-1, 1, (3, 1)))
    copies = _copies(env)
    for _ in range(450):  # through the truncation and the autoreset
        a = rng.uniform(-1, 1, (3, 1))
        ref = env.step(a)
        for c in copies:
            _same(ref, c.step(a))


def test_vector_env_copy_with_per_env_maps_continues_exactly():
    env = SlewCraneVectorEnv(2, params=[DEFAULT_PARAMS, DEFAULT_PARAMS.replace(m=2500.0)])
    env.reset(seed=1)
    a = np.full((2, 1), 0.3)
    env.step(a)
    assert not env._shared
    copies = _copies(env)
    for _ in range(450):
        ref = env.step(a)
        for c in copies:
            _same(ref, c.step(a))


def test_single_env_and_sb3_adapter_copies_continue_exactly():
    from crane_env.vector_env import SlewCraneSB3VecEnv

    env = SlewCraneEnv(randomize=True)
    env.reset(seed=3)
    env.step(np.array([0.4]))
    copies = _copies(env)
    for _ in range(400):
        ref = env.step(np.array([0.4]))
        for c in copies:
            _same(ref, c.step(np.array([0.4])))
        if ref[2] or ref[3]:
            break
    venv = SlewCraneSB3VecEnv(2, seed=0)
    venv.reset()
    copies = _copies(venv)
    for _ in range(420):
        a = np.full((2, 1), 0.2)
        ref = venv.step(a)
        for c in copies:
            got = c.step(a)
            for x, y in zip(ref[:3], got[:3], strict=True):
                np.testing.assert_array_equal(x, y)


# --------------------------------------------------------------------------- models and statistics
@pytest.fixture(scope="module")
def raw_model(tmp_path_factory):
    """A fresh PPO model saved without statistics (as if trained with normalisation)."""
    from stable_baselines3 import PPO

    folder = tmp_path_factory.mktemp("raw")
    PPO("MlpPolicy", gym.make("SlewCrane-v0"), n_steps=32, batch_size=32, seed=0, device="cpu").save(
        folder / "m.zip"
    )
    return folder / "m.zip"


def test_evaluate_refuses_a_model_without_its_statistics(raw_model, tmp_path, capsys):
    args = [
        "--model",
        str(raw_model),
        "--controllers",
        "direct",
        "--horizon",
        "2",
        "--no-plots",
        "--out",
        str(tmp_path),
    ]
    assert evaluate.main(args) == 2
    err = capsys.readouterr().err
    assert "m_vecnormalize.pkl" in err and "--raw-obs" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "metrics.json").exists()
    assert evaluate.main([*args, "--raw-obs"]) == 0  # explicitly a model trained without normalisation
    assert (tmp_path / "metrics.json").exists()


# --------------------------------------------------------------------------- train.py: runs and resume
@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "run"
    assert train.main(tiny_run(out)) == 0
    return out


def test_resume_takes_the_runs_own_configuration(finished_run, tmp_path):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    before = yaml.safe_load((run / "config.yml").read_text())
    assert train.main(["--resume", str(run), "-n", "256", "--no-progress-bar", "--no-final-eval"]) == 0
    after = yaml.safe_load((run / "config.yml").read_text())
    assert (
        after["hyperparams"] == before["hyperparams"] and after["n_envs"] == 2 and after["n_timesteps"] == 256
    )
    assert yaml.safe_load((run / "summary.yml").read_text())["timesteps"] == 256


def test_resume_refuses_flags_that_would_change_the_run(finished_run, capsys):
    with pytest.raises(SystemExit) as exit_:
        train.main(["--resume", str(finished_run), "--n-envs", "8", "--hyperparams", "gamma:0.9"])
    assert exit_.value.code == 2
    assert "drop --hyperparams, --n-envs" in capsys.readouterr().err


def test_resume_refuses_missing_corrupted_or_mismatched_checkpoints(finished_run, tmp_path, capsys):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    ckpt = run / "checkpoints" / "ckpt_128"
    stats = Path(str(ckpt) + "_vecnormalize.pkl")
    # statistics missing while the run normalises: refused (it would train on raw observations)
    stats.rename(tmp_path / "stats.pkl")
    assert train.main(["--resume", str(run)]) == 2
    assert "statistics" in capsys.readouterr().err
    # corrupted statistics, corrupted checkpoint
    stats.write_bytes(b"garbage")
    assert train.main(["--resume", str(run)]) == 2
    assert "ckpt_128_vecnormalize.pkl" in capsys.readouterr().err
    (tmp_path / "stats.pkl").rename(stats)
    ckpt.with_suffix(".zip").write_bytes(b"not a zip")
    assert train.main(["--resume", str(run)]) == 2
    assert "ckpt_128.zip" in capsys.readouterr().err
    # a checkpoint of another algorithm than the run's (config.yml)
    from stable_baselines3 import SAC

    SAC("MlpPolicy", gym.make("SlewCrane-v0"), buffer_size=64, device="cpu").save(ckpt.with_suffix(".zip"))
    assert train.main(["--resume", str(run)]) == 2
    err = capsys.readouterr().err
    assert "ckpt_128.zip" in err and "Traceback" not in err
    # no config.yml: nothing to resume with
    assert train.main(["--resume", str(tmp_path)]) == 2
    assert "config.yml" in capsys.readouterr().err


def test_ctrl_c_prints_a_resume_command_that_needs_only_the_run_folder(
    finished_run, tmp_path, monkeypatch, capsys
):
    calls = []

    def interrupted_learn(self, *args, **kwargs):
        calls.append(1)
        raise KeyboardInterrupt

    from stable_baselines3 import PPO

    monkeypatch.setattr(PPO, "learn", interrupted_learn)
    out = tmp_path / "run"
    assert train.main(tiny_run(out)) == 130 and calls
    assert f"resume with: python train.py --resume {out}\n" in capsys.readouterr().err


def test_one_run_owns_its_folder(finished_run, tmp_path, capsys):
    from filelock import FileLock

    from agents.runs import LOCK_NAME

    # a new run into a finished run's folder: refused (it would report that run's best model)
    assert train.main(tiny_run(finished_run)) == 2
    err = capsys.readouterr().err
    assert "already holds a run" in err and "--overwrite" in err and f"--resume {finished_run}" in err
    # a folder another run is writing: refused, saying why
    busy = tmp_path / "busy"
    busy.mkdir()
    with FileLock(str(busy / LOCK_NAME)):
        assert train.main(tiny_run(busy)) == 2
        assert "in use by another run" in capsys.readouterr().err
    # --overwrite replaces the old run
    import shutil

    run = tmp_path / "old"
    shutil.copytree(finished_run, run)
    (run / "best_model.zip").write_bytes(b"stale")
    assert train.main(tiny_run(run, "--overwrite")) == 0
    assert (run / "best_model.zip").read_bytes() != b"stale"


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--optimize", "--eval-freq", "0"], "--optimize needs evaluations"),
        (["--seed", "1e400"], "--seed: must be a finite number"),
        (["--seed", "-1"], "--seed: must be in [0"),
        (["--eval-horizon", "inf"], "--eval-horizon: must be a finite number"),
        (["--eval-horizon", "nan"], "--eval-horizon: must be a finite number"),
        (["-n", "1.5"], "must be an integer"),
        (["--n-envs", "0"], "must be >= 1"),
        (["--env", "CartPole-v1"], "invalid choice"),
    ],
)
def test_train_cli_rejects_meaningless_settings(argv, msg, capsys):
    with pytest.raises(SystemExit) as exit_:
        train.main(["--algo", "ppo", *argv])
    assert exit_.value.code == 2 and msg in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--controllers", ""], "names no controller"),
        (["--controllers", " , "], "names no controller"),
        (["--sweep", "--sweep-factors", "1,inf"], "--sweep-factors: must be a finite number"),
        (["--sweep", "--sweep-factors", "0"], "--sweep-factors: must be positive"),
    ],
)
def test_evaluate_cli_rejects_meaningless_settings(argv, msg, tmp_path, capsys):
    assert evaluate.main([*argv, "--no-model", "--out", str(tmp_path)]) == 2
    assert msg in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--horizon", "inf"], "--horizon: must be a finite number"),
        (["--horizon", "1e400"], "--horizon: must be a finite number"),
        (["--horizon", "-3"], "--horizon: must be positive"),
        (["--episodes", "0"], "--episodes: must be >= 1"),
        (["--seed", "1e400"], "--seed: must be a finite number"),
        (["--env", "CartPole-v1"], "invalid choice"),
    ],
)
def test_evaluate_argparse_rejects_bad_numbers_and_envs(argv, msg, capsys):
    with pytest.raises(SystemExit) as exit_:
        evaluate.main([*argv, "--no-model"])
    assert exit_.value.code == 2 and msg in capsys.readouterr().err


def test_unwritable_folders_are_refused_before_the_work(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert evaluate.main(["--no-model", "--controllers", "direct", "--out", str(blocker / "out")]) == 2
    assert "--out" in capsys.readouterr().err
    assert train.main(tiny_run(blocker / "run")) == 2
    assert "--out" in capsys.readouterr().err and not (tmp_path / "run").exists()
    assert train.main(tiny_run(tmp_path / "run", "--tensorboard", str(blocker / "tb"))) == 2
    assert "--tensorboard" in capsys.readouterr().err and not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "url, msg",
    [
        ("not a url", "cannot open the Optuna storage"),
        ("mysql://user@127.0.0.1:1/db", "driver is not installed"),
        ("postgresql://user@127.0.0.1:1/db", "cannot open the Optuna storage"),
    ],
)
def test_bad_optuna_storages_are_one_line_errors(url, msg, tmp_path, capsys):
    argv = ["--algo", "ppo", "--optimize", "--storage", url, "--out", str(tmp_path / "tune"), "-n", "64"]
    assert train.main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and url in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "tune").exists()  # nothing created


def test_subproc_vec_env_workers_find_the_envs():
    venv = rl.make_vec_env("SlewCrane-v0", 1, "subproc", seed=0)
    try:
        obs = venv.reset()
        obs, rewards, _dones, _infos = venv.step(np.full((1, 1), 0.1, dtype=np.float32))
        assert obs.shape == (1, 11) and np.isfinite(rewards).all()
    finally:
        venv.close()


# --------------------------------------------------------------------------- envs
def test_render_of_a_non_finite_state_is_a_frame_not_an_error():
    from crane_env.render import FRAME_SIZE, render_frame

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for x in (np.full(9, np.nan), np.full(9, np.inf), np.array([np.inf, -np.inf] * 4 + [1.0])):
            frame = render_frame(x, DEFAULT_PARAMS, DEFAULT_PARAMS.omega_star, time=1.0)
            assert frame.shape == (FRAME_SIZE[1], FRAME_SIZE[0], 3) and frame.dtype == np.uint8


@pytest.mark.parametrize(
    "ranges, msg",
    [
        ({"M0": (1e3, 2e5)}, "M0 (200000.0) must be below Mk"),
        ({"M_max": (2e4, 3e5)}, "must be below M_max (20000.0)"),
        ({"m": (-1.0, 5.0)}, "CraneParams.m must be positive"),
    ],
)
def test_param_ranges_that_can_draw_an_invalid_plant_are_refused_up_front(ranges, msg):
    for make in (
        lambda: SlewCraneEnv(randomize=True, param_ranges=ranges),
        lambda: SlewCraneVectorEnv(2, randomize=True, param_ranges=ranges),
    ):
        with pytest.raises(ValueError, match="param_ranges can draw an invalid plant") as exc:
            make()
        assert msg in str(exc.value)
    env = SlewCraneEnv(randomize=True)
    with pytest.raises(ValueError, match="param_ranges can draw an invalid plant"):
        env.reset(options={"param_ranges": ranges})


def test_plants_too_extreme_for_a_finite_model_are_value_errors():
    for extreme in ({"l": 1e-200}, {"c": 1e300}):
        with pytest.raises(ValueError, match=r"no finite model|n_substeps"):
            SlewCraneEnv(params=DEFAULT_PARAMS.replace(**extreme))


@pytest.mark.parametrize(
    "action",
    [
        np.array([0.5 + 1j]),
        np.array(["0.5"]),
        np.array([0.5], dtype=object),
        np.array(["2020-01-01"], dtype="datetime64[D]"),
    ],
)
def test_actions_that_are_not_real_numbers_are_refused_not_cast(action):
    env, venv = SlewCraneEnv(), SlewCraneVectorEnv(1)
    env.reset()
    venv.reset()
    with pytest.raises(ValueError, match="action must be real numbers"):
        env.step(action)
    with pytest.raises(ValueError, match="actions must be real numbers"):
        venv.step(action.reshape(1, 1))
