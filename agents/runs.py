"""Run folders: one run owns its folder (:func:`own_run_dir`), and a run resumes from its own
configuration (:func:`resumed_config`).

* A lock file (``.train.lock``, :mod:`filelock`: released by the OS when the process dies) keeps
  a second ``train.py`` out of a folder a run is writing. A run that ends (finished, interrupted
  by Ctrl-C after its checkpoint, or failed) removes it, still holding the lock (filelock never
  counts the lock of an unlinked file as held); a killed run's file is left, but holds no lock
  (the OS released it), so it never blocks the next run or ``--resume``.
* A new run refuses a folder that already holds a run (its ``config.yml``), so that it never
  reports another run's best model; ``overwrite=True`` clears that run's files first.
* ``--resume RUN_DIR`` takes the algorithm, env, flags and hyperparameters from the run's
  ``config.yml`` (what :func:`agents.rl.trainer.build` wrote), so the resume command needs nothing else.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from agents.rl.config import TrainConfig

LOCK_NAME = ".train.lock"
CONFIG_NAME = "config.yml"
#: What a run leaves in its folder (removed by ``overwrite``): files, globs and folders.
RUN_FILES = (
    "config.yml",
    "summary.yml",
    "kickstart.yml",
    "evaluations.npz",
    "eval_yardsticks.csv",
    "metrics.json",
    "metrics.md",
    "model*.zip",
    "model*.pkl",
    "best_model*",
    "*.png",
)
RUN_DIRS = ("checkpoints",)
#: config.yml keys that map onto TrainConfig fields of the same name.
CONFIG_FIELDS = (
    "algo",
    "env_id",
    "seed",
    "n_timesteps",
    "n_envs",
    "vec_env",
    "device",
    "eval_freq",
    "eval_episodes",
    "eval_horizon",
    "save_freq",
    "torch_threads",
    "tensorboard",
)


def run_dir_of(resume: Path) -> Path:
    """The run folder of ``--resume PATH``: the folder itself, or a checkpoint's run folder."""
    resume = Path(resume)
    if resume.is_dir():
        return resume
    return resume.parent.parent if resume.parent.name == "checkpoints" else resume.parent


def read_run_config(run_dir: Path) -> dict[str, Any]:
    """The ``config.yml`` of a run folder.

    Raises:
        ValueError: if it is missing or not a mapping of the run's configuration.
    """
    path = Path(run_dir) / CONFIG_NAME
    if not path.is_file():
        raise ValueError(f"{path}: missing; --resume needs the run's folder (with its config.yml)")
    try:
        cfg = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, OSError) as exc:
        raise ValueError(f"{path}: unreadable ({type(exc).__name__})") from None
    if not isinstance(cfg, dict) or not isinstance(cfg.get("hyperparams"), dict) or "algo" not in cfg:
        raise ValueError(f"{path}: not a run configuration (needs algo and hyperparams)")
    return cfg


def resumed_config(resume: Path, **changes: Any) -> TrainConfig:
    """A :class:`~agents.rl.config.TrainConfig` that continues the run of ``resume`` (folder or checkpoint)
    with its own configuration; ``changes`` (e.g. a larger ``n_timesteps``) override it."""
    if not Path(resume).exists():
        raise ValueError(f"--resume {resume}: no such file or folder")
    saved = read_run_config(run_dir_of(resume))
    fields = {k: saved[k] for k in CONFIG_FIELDS if saved.get(k) is not None}
    if "tensorboard" in fields:
        fields["tensorboard"] = Path(fields["tensorboard"])
    return TrainConfig(**{**fields, "hyperparams": saved["hyperparams"], "resume": Path(resume), **changes})


def clear_run(run_dir: Path) -> None:
    """Remove the files a run leaves (:data:`RUN_FILES`, :data:`RUN_DIRS`) from ``run_dir``."""
    for pattern in RUN_FILES:
        for path in run_dir.glob(pattern):
            if path.is_file():
                path.unlink()
    for name in RUN_DIRS:
        shutil.rmtree(run_dir / name, ignore_errors=True)


def held_run_message(run_dir: Path, default_folder: bool = False) -> str:
    """Why a new run is refused ``run_dir`` (it holds a run) and the ways to run again; ``--seed N``
    is among them when ``run_dir`` is the default folder (``--out`` not given)."""
    ways = ["--out DIR for a new folder"]
    if default_folder:
        ways.append("--seed N for another seed's folder")
    ways += [
        f"--resume {run_dir} to continue it (with a larger -n if it finished)",
        "or --overwrite to replace it",
    ]
    message = f"{run_dir} already holds a run ({CONFIG_NAME}): pass {', '.join(ways)}"
    if os.environ.get("MAKELEVEL"):  # (run by make: the flags go into ARGS)
        message += ' (with make: make train ARGS="--out DIR")'
    return message


@contextlib.contextmanager
def own_run_dir(
    run_dir: Path,
    resume: bool = False,
    overwrite: bool = False,
    resumed_from: Path | None = None,
    default_folder: bool = False,
) -> Iterator[Path]:
    """Hold ``run_dir`` for one run (create it, lock it); refuse it if another run holds it, or,
    for a new run, if it holds a finished one (unless ``overwrite``: then its files are removed;
    the message, :func:`held_run_message`, names ``--seed`` when ``default_folder``).
    A run resumed from another folder's checkpoint (``resumed_from``, its ``--resume``) is refused
    a ``run_dir`` that holds a run of its own (it would replace that run's model and config.yml).
    When the run ends, however it ends, the lock file is removed (before the lock is released).

    Raises:
        ValueError: saying why the folder cannot be used and what to do.
    """
    from filelock import FileLock, Timeout

    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(run_dir / LOCK_NAME))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        raise ValueError(
            f"{run_dir} is in use by another run (lock {run_dir / LOCK_NAME} is held); "
            "wait for it to finish or choose another --out"
        ) from None
    try:
        if resumed_from is not None and (run_dir / CONFIG_NAME).exists():
            source = run_dir_of(resumed_from)
            if source.resolve() != run_dir.resolve():
                raise ValueError(
                    f"--out {run_dir} already holds another run ({CONFIG_NAME}); resuming "
                    f"{resumed_from} there would replace it: choose another --out, or leave --out "
                    f"out to continue in {source}"
                )
        if not resume and (run_dir / CONFIG_NAME).exists():
            if not overwrite:
                raise ValueError(held_run_message(run_dir, default_folder))
            clear_run(run_dir)
        yield run_dir
    finally:
        # unlinked while held: a run that opened the file in the meantime and then gets its lock
        # holds an unlinked file, which filelock never counts as held (st_nlink 0): no two owners
        with contextlib.suppress(OSError):  # (Windows: filelock removes it on release)
            (run_dir / LOCK_NAME).unlink()
        lock.release()


def ship(run_dir: Path, models_dir: Path, source: str) -> Path:
    """Copy a finished run's ``best_model.zip`` and its statistics to ``models_dir/<algo>_<env id>.zip``
    (``_vecnormalize.pkl`` beside it) with its card ``<algo>_<env id>.yml``: the command that made it
    (``source``), its best evaluation, the training's wall time and steps, and the run's configuration.

    Raises:
        ValueError: naming the file, if the run has no best model or no ``summary.yml``.
    """
    from agents.policy import VECNORM_SUFFIX

    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    best, summary_path = run_dir / "best_model.zip", run_dir / "summary.yml"
    for path in (best, summary_path):
        if not path.is_file():
            raise ValueError(f"{path}: missing; ship needs a finished run")
    summary = yaml.safe_load(summary_path.read_text())
    stem = Path(models_dir) / f"{cfg['algo']}_{cfg['env_id']}"
    stem.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(best, stem.with_suffix(".zip"))
    stats = run_dir / ("best_model" + VECNORM_SUFFIX)
    if stats.is_file():
        shutil.copyfile(stats, str(stem) + VECNORM_SUFFIX)
    card = {
        "algo": cfg["algo"],
        "env_id": cfg["env_id"],
        "source": source,
        "best_eval": summary.get("best_eval"),
        "training_wall_time_s": summary.get("wall_time_s"),
        "training_steps": summary.get("timesteps"),
        "config": cfg,
    }
    stem.with_suffix(".yml").write_text(yaml.safe_dump(card, sort_keys=False))
    return stem.with_suffix(".zip")
