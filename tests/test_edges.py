"""Issue "Every edge closed": each case a clear error (exit 2, one line naming the problem) or the
right behaviour. Data lost (resuming into another run's folder, the evaluation history of a
resumed run, reports of distinct angles in one folder), silently wrong (a model scored on another
task than its card's, parallel Optuna workers repeating each other), tracebacks (unknown env
arguments, horizons too long for memory, overflowing plants) and poor or missing errors.
"""

from __future__ import annotations

import functools
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import evaluate
import train
from agents.cli import MAX_HORIZON
from tiny_runs import one_line_error, tiny_run

SHIPPED = Path(__file__).resolve().parents[1] / "agents" / "models"

_tiny_run = functools.partial(tiny_run, eval_freq=None)  # (the evaluation as each test says)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two finished tiny runs (no evaluations), A and B."""
    root = tmp_path_factory.mktemp("edges")
    for name in ("A", "B"):
        assert train.main(_tiny_run(root / name, "--eval-freq", "0")) == 0
    return root / "A", root / "B"


# --------------------------------------------------------------------------- data lost
def test_resume_into_a_folder_holding_another_run_is_refused(two_runs, tmp_path, capsys):
    a, b = two_runs
    before = {p: (b / p).read_bytes() for p in ("model.zip", "config.yml")}
    assert train.main(["--resume", str(a / "checkpoints" / "ckpt_128.zip"), "--out", str(b)]) == 2
    err = one_line_error(capsys)
    assert f"--out {b} already holds another run" in err
    assert {p: (b / p).read_bytes() for p in before} == before  # B untouched
    # into its own folder (given as --out) and into a new folder: fine
    run = tmp_path / "A"
    shutil.copytree(a, run)
    ckpt = run / "checkpoints" / "ckpt_128.zip"
    assert train.main(["--resume", str(ckpt), "--out", str(run), "-n", "192", "--no-progress-bar"]) == 0
    assert train.main(["--resume", str(ckpt), "--out", str(tmp_path / "new"), "--no-final-eval"]) == 0
    assert (tmp_path / "new" / "model.zip").is_file()


def test_a_resumed_run_continues_its_evaluation_history(tmp_path):
    run = tmp_path / "run"
    evals = ["--eval-freq", "64", "--eval-horizon", "2"]
    assert train.main(_tiny_run(run, *evals)) == 0
    first = np.load(run / "evaluations.npz")["timesteps"].tolist()
    assert first == [64, 128]
    best = yaml.safe_load((run / "summary.yml").read_text())["best_eval"]
    # resumed (as after Ctrl-C): the history goes on, the best so far is kept
    assert train.main(["--resume", str(run), "-n", "256", "--no-progress-bar", "--no-final-eval"]) == 0
    data = np.load(run / "evaluations.npz")
    assert data["timesteps"].tolist() == [64, 128, 192, 256]
    assert data["results"].shape[0] == 4 and data["ep_lengths"].shape[0] == 4
    after = yaml.safe_load((run / "summary.yml").read_text())["best_eval"]
    assert after and after["timesteps"] in (64.0, 128.0, 192.0, 256.0)
    if after["timesteps"] <= 128:
        assert after == best
    rows = (run / "eval_yardsticks.csv").read_text().splitlines()
    assert len(rows) == 1 + 4


def test_resumed_evaluation_history_keeps_the_best_without_new_evaluations(tmp_path):
    from agents.rl.callbacks import _callbacks

    run = tmp_path / "run"
    assert train.main(_tiny_run(run, "--eval-freq", "64", "--eval-horizon", "2")) == 0
    best = yaml.safe_load((run / "summary.yml").read_text())["best_eval"]
    # resumed to the same step count: nothing to train, the best evaluation is still reported
    assert train.main(["--resume", str(run), "--no-progress-bar", "--no-final-eval"]) == 0
    assert yaml.safe_load((run / "summary.yml").read_text())["best_eval"] == best
    assert np.load(run / "evaluations.npz")["timesteps"].tolist() == [64, 128]
    # a corrupted history: refused, naming it (not silently replaced)
    (run / "evaluations.npz").write_bytes(b"garbage")
    from agents.rl import make_vec_env

    _, Eval = _callbacks()
    with pytest.raises(ValueError, match=r"evaluations\.npz: cannot read the evaluation history"):
        Eval(make_vec_env("SlewCrane-v0", 1), run, [], 2.0, resumed=True)


def test_distinct_target_angles_get_distinct_report_folders(tmp_path, capsys):
    args = ["--env", "SlewCraneMove-v0", "--controllers", "direct", "--no-model", "--horizon", "2"]
    args += ["--no-plots", "--out", str(tmp_path)]
    assert evaluate.main([*args, "--target-angle", "90", "90.0000001"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["theta_90.0000001deg", "theta_90deg"]
    out = capsys.readouterr().out
    assert "## target angle 90 degrees" in out and "## target angle 90.0000001 degrees" in out
    assert evaluate.main([*args, "--target-angle", "90", "90"]) == 2
    assert "--target-angle 90 is given twice" in one_line_error(capsys)


def test_angle_labels():
    from agents.cli.evaluate import angle_labels

    assert angle_labels([30.0, 90.0, 180.0]) == ["30", "90", "180"]
    assert angle_labels([90.0, 90.0000001]) == ["90", "90.0000001"]
    assert len(set(angle_labels([90.0, np.nextafter(90.0, 91.0)]))) == 2
    with pytest.raises(ValueError, match="given twice"):
        angle_labels([45.0, 45.0])


# --------------------------------------------------------------------------- silently wrong
def test_a_model_is_evaluated_on_its_cards_env(tmp_path, capsys):
    stop = SHIPPED / "ppo_SlewCraneStop-v0.zip"
    args = ["--controllers", "direct", "--horizon", "2", "--no-plots", "--out", str(tmp_path)]
    assert evaluate.main(["--model", str(stop), *args]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == (
        f"note: --model {stop} was trained on SlewCraneStop-v0 (its card ppo_SlewCraneStop-v0.yml); "
        "evaluating it there"
    )
    assert "stopping_angle" in out  # the stop's report
    # another task than the card's: refused (case 8: the move's model on the start-up)
    for model, env in ((stop, "SlewCrane-v0"), (SHIPPED / "ppo_SlewCraneMove-v0.zip", "SlewCrane-v0")):
        assert evaluate.main(["--model", str(model), "--env", env, *args]) == 2
        err = one_line_error(capsys)
        assert f"--model {model} was trained on" in err and f"not --env {env}" in err
    # the same task on another plant / sensing: the observation check decides
    assert (
        evaluate.main(
            ["--model", str(SHIPPED / "ppo_SlewCraneRandom-v0.zip"), "--env", "SlewCrane-v0", *args]
        )
        == 0
    )


def test_a_model_that_observes_another_env_is_refused_before_the_rollout(tmp_path, capsys):
    for name in ("ppo_SlewCraneInformed-v0.zip", "ppo_SlewCraneInformed-v0_vecnormalize.pkl"):
        shutil.copy(SHIPPED / name, tmp_path / name)
    args = ["--controllers", "direct", "--horizon", "2", "--no-plots", "--out", str(tmp_path / "o")]
    # no card: the shapes
    assert evaluate.main(["--model", str(tmp_path / "ppo_SlewCraneInformed-v0.zip"), *args]) == 2
    assert "the policy observes (68,), SlewCrane-v0 gives (11,)" in one_line_error(capsys)
    # with its card: which env it was trained on
    model = SHIPPED / "ppo_SlewCraneInformed-v0.zip"
    assert evaluate.main(["--model", str(model), "--env", "SlewCrane-v0", *args]) == 2
    err = one_line_error(capsys)
    assert "the policy observes (68,)" in err and "trained on SlewCraneInformed-v0" in err


def test_parallel_optuna_workers_with_one_seed_draw_different_trials():
    import optuna

    from agents.rl.tune import make_sampler

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.InMemoryStorage()
    first = optuna.create_study(study_name="shared", storage=storage, sampler=make_sampler(0))
    second = optuna.load_study(study_name="shared", storage=storage, sampler=make_sampler(0))
    a, b = first.ask(), second.ask()
    assert a.number != b.number
    assert a.suggest_float("lr", 1e-5, 1e-2, log=True) != b.suggest_float("lr", 1e-5, 1e-2, log=True)
    # one worker alone is still reproducible
    draws = []
    for _ in range(2):
        study = optuna.create_study(sampler=make_sampler(3))
        draws.append([study.ask().suggest_float("x", 0, 1) for _ in range(3)])
    assert draws[0] == draws[1]


# --------------------------------------------------------------------------- train.py errors
@pytest.mark.parametrize(
    "bad, msg",
    [
        (["env_kwargs.foo:1"], "unknown env argument(s) env_kwargs.foo"),
        (["policy_kwargs.log_std_init:nan"], "policy_kwargs.log_std_init must be a finite number"),
        (["policy_kwargs.log_std_init:inf"], "policy_kwargs.log_std_init must be a finite number"),
        (["learning_rate:5e-324"], "learning_rate must be >= 1e-12"),
        (["policy_kwargs.net_arch:[0]"], "layer widths must be integers >= 1"),
        (["policy_kwargs.net_arch:{pi: [64], vf: [-1]}"], "layer widths must be integers >= 1"),
        (["batch_size:1024"], "batch_size 1024 is larger than a rollout (n_steps x n_envs = 64 x 2 = 128)"),
        (["gamma:2"], "gamma must be in (0.0, 1.0]"),
        (["gama:0.9"], "unknown hyperparameter 'gama'"),
        (["n_steps:abc"], "n_steps must be an integer"),
        (["learning_rate:-1"], "learning_rate must be in"),
        (["seed:3"], "set it with --seed"),
        (["normalize:yes please"], "normalize must be a mapping"),
        (["policy_kwargs.bogus:1"], "rejects the hyperparameters"),
    ],
)
def test_bad_hyperparameters_are_one_line_errors(bad, msg, tmp_path, capsys):
    out = tmp_path / "run"
    assert train.main(_tiny_run(out, "--eval-freq", "0", hyperparams=tuple(bad))) == 2
    assert msg in one_line_error(capsys)
    assert not out.exists()


def test_unknown_env_arguments_are_refused_for_every_task(tmp_path, capsys):
    argv = ["--env", "SlewCraneMove-v0", "-n", "64", "--out", str(tmp_path / "r")]
    assert train.main([*argv, "--hyperparams", "env_kwargs.foo:1"]) == 2
    assert "env_kwargs.foo" in one_line_error(capsys)


def test_resume_of_a_missing_path_says_so(capsys):
    assert train.main(["--resume", "/missing/dir"]) == 2
    assert one_line_error(capsys).endswith(" error: --resume /missing/dir: no such file or folder")


def test_a_device_that_is_not_there_is_refused(tmp_path, capsys):
    import torch

    if not torch.cuda.is_available():
        assert train.main(_tiny_run(tmp_path / "r", "--device", "cuda")) == 2
        assert "--device cuda: CUDA is not available on this machine" in one_line_error(capsys)
    assert train.main(_tiny_run(tmp_path / "r", "--device", "bogus")) == 2
    assert "--device bogus: not a torch device" in one_line_error(capsys)
    assert not (tmp_path / "r").exists()


def test_timesteps_rounded_up_to_whole_rollouts_are_said(tmp_path, capsys):
    assert train.main(_tiny_run(tmp_path / "r", "--eval-freq", "0", n=200)) == 0
    out = capsys.readouterr().out
    assert "note: -n 200 rounded up to 256 (whole rollouts of n_steps x n_envs = 64 x 2 = 128)" in out
    assert yaml.safe_load((tmp_path / "r" / "summary.yml").read_text())["timesteps"] == 256
    assert train.main(_tiny_run(tmp_path / "s", "--eval-freq", "0", n=256)) == 0
    assert "rounded up" not in capsys.readouterr().out


def test_eval_horizon_too_long_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_:
        train.main(["--eval-horizon", "1e8"])
    assert (
        exit_.value.code == 2
        and f"--eval-horizon: must be at most {MAX_HORIZON:g} s" in capsys.readouterr().err
    )


# --------------------------------------------------------------------------- evaluate.py errors
def test_horizon_too_long_for_memory_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_:
        evaluate.main(["--horizon", "1e8", "--no-model"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2
    assert "--horizon: must be at most 5000 s (100000 control steps of 50 ms), got '1e8'" in err


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--param", "rho=1e200"], "--param rho=1e+200: no usable plant model (ValueError: CraneParams give"),
        (["--param", "m=3000", "--param", "rho=1e200"], "--param rho=1e+200: no usable plant model"),
        (["--model", "x.zip", "--no-model"], "--model and --no-model contradict each other"),
        (["--raw-obs", "--no-model"], "--raw-obs only applies with --model"),
        (["--sweep-factors", "0.9,1.1", "--no-model"], "--sweep-factors only applies with --sweep"),
    ],
)
def test_evaluate_refuses_flags_it_would_ignore_or_crash_on(argv, msg, tmp_path, capsys):
    assert evaluate.main([*argv, "--controllers", "direct", "--no-plots", "--out", str(tmp_path)]) == 2
    assert msg in one_line_error(capsys)
    assert not (tmp_path / "metrics.json").exists()


def test_a_study_fits_the_files_batch_size_to_its_rollout():
    from agents.rl.config import TrainConfig, load_hyperparams
    from agents.rl.trainer import resolve
    from agents.rl.tune import _batch_fitted

    cfg = TrainConfig(algo="ppo", n_envs=2)  # the file's batch_size (1600) > n_steps (400) x 2
    n_steps = load_hyperparams("ppo", cfg.env_id, {})["n_steps"]
    with pytest.raises(ValueError, match="larger than a rollout"):
        resolve(cfg)
    assert resolve(_batch_fitted(cfg))[0]["batch_size"] == 2 * n_steps
    assert _batch_fitted(TrainConfig(algo="ppo")) == TrainConfig(algo="ppo")


@pytest.mark.parametrize("algo", ["sac", "td3", "tqc"])
def test_an_off_policy_n_step_return_is_not_a_rollout(algo):
    """SAC's, TD3's and TQC's ``n_steps`` is the n-step return of their replay buffer (SB3's
    ``NStepReplayBuffer``), not a rollout: a batch larger than ``n_steps x n_envs`` is no error."""
    from agents.rl.config import TrainConfig
    from agents.rl.trainer import resolve
    from agents.rl.tune import _batch_fitted

    cfg = TrainConfig(algo=algo, n_envs=2, hyperparams={"n_steps": 10, "batch_size": 256})
    hp = resolve(cfg)[0]
    assert (hp["n_steps"], hp["batch_size"]) == (10, 256)
    assert _batch_fitted(cfg) == cfg  # (a study does not lower the batch to a rollout either)
