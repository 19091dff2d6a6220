"""A run's traces and messages (issue "Every edge closed"): no ``.train.lock`` left in a run folder
that a run has ended in, plain progress lines when the output is not a terminal, and the message
of a second run into a folder holding one (how to run again).

Trainings are a few hundred steps.
"""

from __future__ import annotations

import functools
import io
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import train
from agents import rl
from agents.rl.callbacks import progress_line
from agents.runs import LOCK_NAME, own_run_dir
from tiny_runs import tiny_run

ROOT = Path(__file__).resolve().parents[1]
_tiny_run = functools.partial(tiny_run, n=256, eval_freq=128, save_freq=128)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "run"
    assert train.main(_tiny_run(out)) == 0
    return out


# --------------------------------------------------------------------------- case 1: the lock file
def test_a_finished_run_leaves_no_lock_file(finished_run):
    assert (finished_run / "model.zip").is_file() and (finished_run / "summary.yml").is_file()
    assert not (finished_run / LOCK_NAME).exists()


def test_the_lock_file_is_there_while_the_run_writes_its_folder(tmp_path, monkeypatch):
    from agents.rl import trainer

    seen = []
    real = trainer._train_in

    def spy(cfg, trial=None):
        seen.append((cfg.run_dir() / LOCK_NAME).exists())
        return real(cfg, trial)

    monkeypatch.setattr(trainer, "_train_in", spy)
    out = tmp_path / "run"
    assert train.main(_tiny_run(out, "--eval-freq", "0")) == 0
    assert seen == [True] and not (out / LOCK_NAME).exists()


def test_an_interrupted_run_leaves_its_checkpoint_and_no_lock_file(tmp_path, monkeypatch, capsys):
    from stable_baselines3 import PPO

    def interrupted_learn(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(PPO, "learn", interrupted_learn)
    out = tmp_path / "run"
    assert train.main(_tiny_run(out)) == 130
    assert "resume with" in capsys.readouterr().err
    assert list((out / "checkpoints").glob("ckpt_*.zip")) and not (out / LOCK_NAME).exists()


def test_a_refused_start_leaves_no_lock_file_and_another_runs_lock_alone(finished_run, tmp_path, capsys):
    from filelock import FileLock

    assert train.main(_tiny_run(finished_run)) == 2  # holds a run: refused
    assert not (finished_run / LOCK_NAME).exists()
    busy = tmp_path / "busy"
    busy.mkdir()
    with FileLock(str(busy / LOCK_NAME)):  # another run writes it
        assert train.main(_tiny_run(busy)) == 2
        assert "in use by another run" in capsys.readouterr().err
        assert (busy / LOCK_NAME).exists()  # (its lock is not ours to remove)


def test_a_killed_runs_stale_lock_file_blocks_nothing(finished_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    (run / LOCK_NAME).write_text("")  # left by a killed run: the OS released its lock
    assert train.main(["--resume", str(run), "-n", "384", "--no-progress-bar", "--no-final-eval"]) == 0
    assert yaml.safe_load((run / "summary.yml").read_text())["timesteps"] >= 384
    assert not (run / LOCK_NAME).exists()


def test_own_run_dir_removes_the_lock_file_when_the_body_fails(tmp_path):
    with pytest.raises(RuntimeError), own_run_dir(tmp_path / "r") as run_dir:
        assert (run_dir / LOCK_NAME).exists()
        raise RuntimeError("boom")
    assert not (tmp_path / "r" / LOCK_NAME).exists()
    with own_run_dir(tmp_path / "r"):  # and the folder can be owned again
        pass


# --------------------------------------------------------------------------- case 3: progress lines
def test_a_training_piped_to_a_log_prints_plain_progress_lines(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, str(ROOT / "train.py"), *_tiny_run(out)]
    cmd.remove("--no-progress-bar")  # the default: no bar, since stdout is a pipe
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.startswith("progress: ")]
    assert len(lines) >= 2, proc.stdout
    assert lines[0].startswith("progress: 0/256 steps; a line every 10% of them (at least 30 s apart)")
    last = lines[-1]
    assert last.startswith("progress: 256/256 steps (100%), ") and " steps/s, elapsed 0:00:" in last
    assert "remaining ~0:00:00" in last and "; last eval at 256: usable " in last
    assert "\r" not in proc.stdout  # (no progress bar's redraws in the log)


def test_progress_lines_come_every_tenth_of_the_steps(tmp_path):
    stream = io.StringIO()
    from agents.rl import trainer

    cfg = rl.TrainConfig(
        n_timesteps=1280,
        n_envs=2,
        eval_freq=0,
        save_freq=0,
        out=tmp_path / "run",
        hyperparams={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
        final_evaluation=False,
        progress_log=0.0,
    )
    model, callbacks, n, _ = trainer.build(cfg)
    log = callbacks[-1]
    assert type(log).__name__ == "ProgressLog" and log.total == 1280
    log.stream = stream
    model.learn(total_timesteps=n, callback=callbacks)
    lines = stream.getvalue().splitlines()
    # the start, one every 128 steps, the end
    assert len(lines) == 12 and lines[0].startswith("progress: 0/1280 steps")
    assert [int(line.split()[1].split("/")[0]) for line in lines[1:-1]] == list(range(128, 1281, 128))
    assert "last eval" not in lines[-1]  # (no evaluation in this run)


def test_no_progress_lines_in_a_terminal_or_with_the_bar(tmp_path, monkeypatch):
    from agents.rl import trainer

    seen = []

    class Out(io.StringIO):
        terminal = True

        def isatty(self) -> bool:
            return self.terminal

    out = Out()
    monkeypatch.setattr(trainer, "train", lambda cfg: seen.append(cfg) or {"interrupted": True})
    monkeypatch.setattr(sys, "stdout", out)
    assert train.main(["--out", str(tmp_path / "a")]) == 130
    out.terminal = False
    assert train.main(["--out", str(tmp_path / "b"), "--progress-bar"]) == 130
    assert train.main(["--out", str(tmp_path / "c")]) == 130
    assert [(c.progress_bar, c.progress_log) for c in seen] == [(True, None), (True, None), (False, 30.0)]


def test_progress_line_says_steps_rate_times_and_the_last_evaluation():
    summary = {
        "timesteps": 1_000_000.0,
        "usable_fraction": 1.0,
        "within_target": 0.5,
        "beats_direct": 2.0,
        "time_to_usable": 12.34,
        "residual_offset": 0.01,
        "mean_reward": -45.67,
    }
    assert progress_line(1_500_000, 5_000_000, 1_000_000, 500.0, summary) == (
        "progress: 1500000/5000000 steps (30%), 2000 steps/s, elapsed 0:08:20, remaining ~0:29:10; "
        "last eval at 1000000: usable 100%, on target 50%, time to usable 12.3 s, reward -45.7"
    )
    assert progress_line(0, 100, 0, 0.0, None) == (
        "progress: 0/100 steps (0%), 0 steps/s, elapsed 0:00:00, remaining ~?"
    )


# --------------------------------------------------------------------------- case 5: a second run
def _error(capsys) -> str:
    """The one-line error, without its ``prog: error:`` prefix."""
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and ": error: " in err
    return err.split(": error: ", 1)[1]


def test_a_second_run_says_how_to_run_again(finished_run, capsys, monkeypatch):
    monkeypatch.delenv("MAKELEVEL", raising=False)
    assert train.main(_tiny_run(finished_run)) == 2
    assert _error(capsys) == (
        f"{finished_run} already holds a run (config.yml): pass --out DIR for a new "
        f"folder, --resume {finished_run} to continue it (with a larger -n if it finished), or "
        "--overwrite to replace it\n"
    )


def test_a_second_run_in_the_default_folder_names_seed_and_make_args(
    finished_run, tmp_path, capsys, monkeypatch
):
    default = tmp_path / "runs" / "ppo_SlewCrane-v1_0"
    default.parent.mkdir()
    shutil.copytree(finished_run, default)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MAKELEVEL", "1")  # (what make sets for the commands of make train)
    assert train.main(_tiny_run(None)) == 2
    assert _error(capsys) == (
        "runs/ppo_SlewCrane-v1_0 already holds a run (config.yml): pass --out DIR for "
        "a new folder, --seed N for another seed's folder, --resume runs/ppo_SlewCrane-v1_0 to continue "
        "it (with a larger -n if it finished), or --overwrite to replace it (with make: make train "
        'ARGS="--out DIR")\n'
    )
    assert not (default / LOCK_NAME).exists()
