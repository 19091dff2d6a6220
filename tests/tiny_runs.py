"""What the training tests share: the command line of a tiny PPO run and the check of a one-line error."""

from __future__ import annotations

from pathlib import Path

#: PPO's smallest rollout and update (64 steps x 2 envs, one epoch): a run of a few seconds.
PPO_SMOKE = ["n_steps:64", "batch_size:64", "n_epochs:1"]


def tiny_run(
    out: Path | None,
    *extra: str,
    n: int = 128,
    eval_freq: int | None = 0,
    save_freq: int = 64,
    hyperparams: tuple[str, ...] = (),
) -> list[str]:
    """``train.py``'s arguments of a tiny PPO run of ``n`` steps on 2 envs into ``out`` (``None``: the
    default folder), evaluated every ``eval_freq`` steps over 2 s (0: never; ``None``: the default),
    checkpointed every ``save_freq``, with no final evaluation and no progress bar."""
    evals = [] if eval_freq is None else ["--eval-freq", str(eval_freq)]
    if eval_freq:
        evals += ["--eval-horizon", "2"]
    return [
        *["--algo", "ppo", "-n", str(n), "--n-envs", "2", *evals, "--save-freq", str(save_freq)],
        *["--no-final-eval", "--no-progress-bar"],
        *(["--out", str(out)] if out is not None else []),
        *extra,
        "--hyperparams",
        *PPO_SMOKE,
        *hyperparams,
    ]


def one_line_error(capsys) -> str:
    """What was written to stderr: one line, no traceback (asserted)."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err
