"""The callbacks of a run: periodic checkpoints, and the evaluation that keeps the best model by
the yardsticks (spec §4) rather than by the reward; the best-model order itself; the plain
progress lines of a run whose output is not a terminal (:func:`_progress_log`, :func:`progress_line`).

The SB3 classes are made by :func:`_callbacks` and :func:`_progress_log` (SB3 is imported only
when a run is built).
"""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.reporting import episode_ratio, iqm
from agents.rl.config import EVAL_NOISE_SEED
from agents.rl.model import save_model
from crane_env.metrics import SPEED_TOL, beats

#: The issue's quality bar: a start-up within this factor of the LP limit (spec §4) is on target;
#: the best-model selection counts the yardsticks beaten against the direct start only for those.
TARGET_OVER_LP = 1.5
#: The speed a model selected for a task with a speed limit may reach, over that limit (spec §8: 2 %).
SPEED_BAR = 1.0 + SPEED_TOL


def _callbacks():
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class CheckpointSaver(BaseCallback):
        """Every ``save_freq`` env steps save ``checkpoints/ckpt_<N>`` (model, statistics, replay buffer)."""

        def __init__(self, folder: Path, save_freq: int):
            super().__init__()
            self.folder, self.save_freq, self._last = folder, int(save_freq), 0

        def _on_training_start(self) -> None:
            self._last = self.num_timesteps

        def _on_step(self) -> bool:
            if self.save_freq > 0 and self.num_timesteps - self._last >= self.save_freq:
                self._last = self.num_timesteps
                save_model(self.model, self.folder / f"ckpt_{self.num_timesteps}", replay_buffer=True)
            return True

    class YardstickEvalCallback(EvalCallback):
        """EvalCallback that also measures the spec §4 yardsticks and keeps the best by them.

        Every ``eval_freq`` env steps: SB3's evaluation of the mean episode reward (logged,
        ``evaluations.npz``), then the deterministic policy's start-up over ``horizon`` s on
        each evaluation plant, judged against that plant's direct start and LP limit. The best
        model is the one with, in this order of precedence:

        1. the most usable starts (``usable_fraction``);
        2. the most starts within :data:`TARGET_OVER_LP` times the LP limit (``within_target``) and,
           for a task with a speed limit (the move), never above it by more than the band's 2 %
           (spec §8; a faster move that breaks the limit is not on target);
        3. the most yardsticks beaten against the direct start, counted on those starts only
           (``beats_direct``, mean over plants; a start outside the target counts 0, so a slow
           but gentle start never outranks a fast one);
        4. the smallest mean ``time_to_usable``; 5. the highest mean reward.

        With the aligned reward (``by_time``: the ``-v1`` envs, manual mode; spec §11) the task is the
        time itself, so 4 comes before 3 (the yardsticks beaten only break a tie).

        Each summary also has the ``ratio`` of ``time_to_usable`` to the case's LP limit (the IQM
        over the cases, :func:`agents.reporting.episode_ratio`; ``inf`` never usable) and the
        ``wall_time_s`` since training started (evaluations included): a learning curve against env
        steps and wall time. It is saved as ``best_model.zip`` with its statistics. A ``resumed`` run
        starts from the best score in its folder's ``eval_yardsticks.csv`` (and reports that evaluation as its
        best until a better one), and continues its folder's ``evaluations.npz`` (the history is
        loaded and appended to); a new run starts from none.
        """

        def __init__(
            self,
            eval_env,
            run_dir: Path,
            cases: list,
            horizon: float,
            trial=None,
            resumed: bool = False,
            env_id: str = "SlewCrane-v1",
            sensing: dict[str, Any] | None = None,
            residual=None,
            by_time: bool = False,
            **kwargs,
        ):
            super().__init__(eval_env, best_model_save_path=None, log_path=str(run_dir), **kwargs)
            self.run_dir, self.cases, self.horizon, self.trial = run_dir, cases, horizon, trial
            from agents.evaluation import env_task, nominal_env_id

            self.task = env_task(env_id)
            self.env_id = nominal_env_id(env_id)  # (the plants of the cases are given: the nominal env)
            # the training env's sensors and plant measurement (sensing_kwargs)
            self.sensing = dict(sensing or {})
            self.resumed = resumed
            self.by_time = by_time
            self.residual = residual  # (a residual policy's base: agents.residual.ResidualBase)
            self.best_score: tuple = (-math.inf,)
            self.best_summary: dict[str, Any] = {}
            self.last_summary: dict[str, Any] = {}  # (the latest evaluation's: the progress lines')
            self._csv = run_dir / "eval_yardsticks.csv"
            # per case: the direct start's yardsticks, the time_to_usable target and the LP limit [s]
            self.references: list[tuple[dict[str, Any], float, float]] = []
            self._t0 = time.perf_counter()
            if resumed:
                self._load_history()
                # a resumed run's best so far is the bar to beat (and its best evaluation until beaten)
                if (run_dir / "best_model.zip").exists():
                    self.best_score, self.best_summary = best_logged(self._csv, by_time)

        def _load_history(self) -> None:
            """Continue the run folder's ``evaluations.npz`` (SB3's lists, appended to at each evaluation)."""
            path = Path(f"{self.log_path}.npz")
            if not path.is_file():
                return
            try:
                with np.load(path) as data:
                    timesteps = [int(t) for t in data["timesteps"]]
                    results = [list(map(float, r)) for r in data["results"]]
                    lengths = [list(map(int, n)) for n in data["ep_lengths"]]
                    successes = [list(map(bool, x)) for x in data["successes"]] if "successes" in data else []
            except Exception as exc:  # noqa: BLE001 - a corrupted npz raises anything
                raise ValueError(
                    f"{path}: cannot read the evaluation history ({type(exc).__name__}: {exc}); "
                    "move it away to resume without it"
                ) from None
            if not len(timesteps) == len(results) == len(lengths):
                raise ValueError(f"{path}: timesteps, results and ep_lengths differ in length")
            self.evaluations_timesteps, self.evaluations_results = timesteps, results
            self.evaluations_length, self.evaluations_successes = lengths, successes
            if results:
                means = [float(np.mean(r)) for r in results]
                self.best_mean_reward, self.last_mean_reward = max(means), means[-1]

        def _init_callback(self) -> None:
            super()._init_callback()
            from agents.baselines import lp_limit, make_baseline
            from agents.evaluation import evaluate_controller

            self.references = []
            segments = self.task.segmented  # (manual mode: the limits are per segment)
            for c in self.cases:
                _, direct = evaluate_controller(
                    make_baseline("direct", c.plant, task=self.task, theta=c.theta),
                    c.plant,
                    horizon=self.horizon,
                    env_id=self.env_id,
                    options=c.options,
                )
                limit = math.nan if segments else lp_limit(c.plant, task=self.task, theta=c.theta)[0]
                self.references.append((direct, TARGET_OVER_LP * limit, limit))

        def _on_training_start(self) -> None:
            super()._on_training_start()
            self._t0 = time.perf_counter()

        def _on_step(self) -> bool:
            eval_now = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            keep_going = super()._on_step()
            if eval_now:
                summary = self.yardstick_summary()
                score = selection_score(summary, self.by_time)
                for k, v in summary.items():
                    self.logger.record(f"eval/{k}", v)
                self._append_csv(summary)
                self.last_summary = summary
                if score > self.best_score:
                    self.best_score, self.best_summary = score, summary
                    save_model(self.model, self.run_dir / "best_model")
                if self.trial is not None:
                    import optuna

                    self.trial.report(trial_objective(summary), step=self.num_timesteps)
                    if self.trial.should_prune():
                        raise optuna.TrialPruned()
            return keep_going

        def yardstick_summary(self) -> dict[str, float]:
            from agents.evaluation import evaluate_controller
            from agents.policy import SB3Policy

            policy = SB3Policy(self.model, self.model.get_vec_normalize_env(), residual=self.residual)
            ttu, reached, on_target, beaten, resid, ratios = [], [], [], [], [], []
            for k, (c, (direct, target, limit)) in enumerate(zip(self.cases, self.references, strict=True)):
                _, m = evaluate_controller(
                    policy,
                    c.plant,
                    horizon=self.horizon,
                    env_id=self.env_id,
                    options=c.options,
                    seed=EVAL_NOISE_SEED + k,
                    **self.sensing,
                )
                t = case_time(m, self.task)
                reached.append(t is not None)
                ttu.append(t if t is not None else self.horizon)
                on_target.append(on_target_case(m, target, self.task, c.plant.omega_star))
                beaten.append(sum(beats(m, direct, self.task).values()) if on_target[-1] else 0)
                resid.append(max(m["residual_d_g"], m["residual_d_p"]))
                ratios.append(episode_ratio(m, limit))
            return {
                "timesteps": float(self.num_timesteps),
                "usable_fraction": float(np.mean(reached)),
                "within_target": float(np.mean(on_target)),
                "beats_direct": float(np.mean(beaten)),
                "time_to_usable": float(np.mean(ttu)),
                "residual_offset": float(np.mean(resid)),
                "mean_reward": float(self.last_mean_reward),
                "ratio": iqm(ratios),
                "wall_time_s": time.perf_counter() - self._t0,
            }

        def _append_csv(self, row: dict[str, float]) -> None:
            new = not self._csv.exists() or self._csv.stat().st_size == 0
            fields = list(row)
            if not new:  # (a resumed run's log of an older format keeps its columns)
                with self._csv.open(newline="") as fh:
                    fields = next(csv.reader(fh), None) or fields
            with self._csv.open("a", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
                if new:
                    w.writeheader()
                w.writerow(row)

    return CheckpointSaver, YardstickEvalCallback


def entropy_schedule(value: str):
    """An SB3 callback that sets an on-policy model's ``ent_coef`` from the schedule ``value``
    (``lin_<c>``: ``c`` times the progress remaining; ``step_<c>_<f>``: ``c`` for the first fraction ``f``
    of the run, 0 after; :func:`agents.validation.schedule`) before each update (``ent_coef: lin_0.01``
    in a hyperparameter file). The entropy bonus keeps the policy's exploration noise up; decayed, the
    noise may shrink as the return asks (the linear decay did worse than the constant bonus on the stop
    from scratch; the bonus switched off for the run's end, docs/experiments.md, "The exploration
    noise at the end")."""
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.validation import schedule

    class EntropySchedule(BaseCallback):
        def __init__(self):
            super().__init__()
            self.schedule = schedule("ent_coef", value)

        def _set(self) -> None:
            self.model.ent_coef = float(self.schedule(self.model._current_progress_remaining))

        def _on_training_start(self) -> None:
            self._set()

        def _on_rollout_end(self) -> None:  # (SB3 updates the progress after the rollout: one behind)
            self._set()

        def _on_step(self) -> bool:
            return True

    return EntropySchedule()


#: The plain progress lines: one every this fraction of the run's steps, at least ``min_interval`` s apart.
PROGRESS_FRACTION = 0.1


def _progress_log():
    from stable_baselines3.common.callbacks import BaseCallback

    class ProgressLog(BaseCallback):
        """Plain progress lines (:func:`progress_line`) for a run whose output is not a terminal
        (``make train > train.log``), where the progress bar is off: one when training starts, one
        every :data:`PROGRESS_FRACTION` of the steps but at least ``min_interval`` s after the last
        (whichever comes later), and one when it ends. ``evaluation`` (the yardstick callback) gives
        the last evaluation's headline. Flushed, so that a log shows them as they come."""

        def __init__(self, total: int, min_interval: float = 30.0, evaluation=None, stream=None):
            super().__init__()
            self.total, self.min_interval, self.evaluation = int(total), float(min_interval), evaluation
            self.stream = stream
            self._step = max(1, int(self.total * PROGRESS_FRACTION))
            self._start_steps, self._t0, self._next, self._last_t = 0, 0.0, 0, 0.0

        def _print(self, line: str) -> None:
            print(line, file=self.stream or sys.stdout, flush=True)

        def _on_training_start(self) -> None:
            self._start_steps, self._t0 = self.num_timesteps, time.monotonic()
            self._last_t, self._next = self._t0, self.num_timesteps + self._step
            self._print(
                f"progress: {self.num_timesteps}/{self.total} steps; a line every "
                f"{PROGRESS_FRACTION:.0%} of them (at least {self.min_interval:g} s apart)"
            )

        def _line(self) -> str:
            summary = getattr(self.evaluation, "last_summary", None) or None
            elapsed = time.monotonic() - self._t0
            return progress_line(
                self.num_timesteps, self.total, self.num_timesteps - self._start_steps, elapsed, summary
            )

        def _on_step(self) -> bool:
            if self.num_timesteps >= self._next:
                now = time.monotonic()
                if now - self._last_t >= self.min_interval:
                    self._last_t = now
                    self._next = self.num_timesteps + self._step
                    self._print(self._line())
            return True

        def _on_training_end(self) -> None:
            self._print(self._line())

    return ProgressLog


def _clock(seconds: float) -> str:
    """``h:mm:ss`` of a duration."""
    s = max(0, round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def progress_line(done: int, total: int, steps: int, elapsed: float, summary: dict[str, Any] | None) -> str:
    """One plain progress line: ``done``/``total`` env steps, the env steps/s of this session's ``steps``
    over ``elapsed`` s (evaluations included), the elapsed and estimated remaining time, and the
    headline of the last evaluation (``summary``, :class:`YardstickEvalCallback`'s), if any."""
    rate = steps / elapsed if elapsed > 0 else 0.0
    left = max(0, total - done)
    eta = _clock(left / rate) if rate > 0 else "?"
    line = (
        f"progress: {done}/{total} steps ({min(done / max(total, 1), 1.0):.0%}), {rate:.0f} steps/s, "
        f"elapsed {_clock(elapsed)}, remaining ~{eta}"
    )
    if summary:
        line += (
            f"; last eval at {int(summary['timesteps'])}: usable {summary['usable_fraction']:.0%}, "
            f"on target {summary['within_target']:.0%}, time to usable {summary['time_to_usable']:.1f} s, "
            f"reward {summary['mean_reward']:.1f}"
        )
    return line


def case_time(yardsticks: dict[str, Any], task) -> float | None:
    """One evaluation case's headline time [s]: ``time_to_usable`` (``None``: never usable); manual
    mode's (spec §10): the slowest segment's settle time (``None``: a segment never settled)."""
    if task.segmented:
        return yardsticks["settle_time_max"]
    return yardsticks["time_to_usable"]


def on_target_case(yardsticks: dict[str, Any], target: float, task, omega: float) -> bool:
    """Whether one evaluation case is on target for the best-model selection: usable within
    ``target`` seconds and, for a task with a speed limit, never faster than :data:`SPEED_BAR` times it;
    manual mode's: every segment settled and the median ``settle_time / limit`` within
    :data:`TARGET_OVER_LP`."""
    if task.segmented:
        r = yardsticks.get("settle_ratio_median")
        return yardsticks["settle_time_max"] is not None and r is not None and r <= TARGET_OVER_LP
    t = yardsticks["time_to_usable"]
    keeps = task.speed_limit is None or yardsticks["peak_speed"] <= SPEED_BAR * task.speed_limit * omega
    return t is not None and t <= target and keeps


def selection_score(summary: dict[str, float], by_time: bool = False) -> tuple[float, ...]:
    """The best-model order of :class:`YardstickEvalCallback` (higher is better), from its summary;
    ``by_time`` (the aligned reward's envs): the time before the yardsticks beaten."""
    time, beaten = -summary["time_to_usable"], summary["beats_direct"]
    ranked = (time, beaten) if by_time else (beaten, time)
    return (summary["usable_fraction"], summary["within_target"], *ranked, summary["mean_reward"])


def best_logged(path: Path, by_time: bool = False) -> tuple[tuple[float, ...], dict[str, float]]:
    """The best :func:`selection_score` (``by_time`` as there) among the evaluations logged in
    ``eval_yardsticks.csv``, and that evaluation's row (``(-inf,)`` and ``{}`` without any; rows of
    an older format, without the score's columns, are skipped)."""
    best: tuple[float, ...] = (-math.inf,)
    best_row: dict[str, float] = {}
    if path.exists():
        with path.open(newline="") as fh:
            for row in csv.DictReader(fh):
                try:
                    values = {k: float(v) for k, v in row.items()}
                    score = selection_score(values, by_time)
                except (KeyError, TypeError, ValueError):
                    continue
                if score > best:
                    best, best_row = score, values
    return best, best_row


def best_logged_score(path: Path) -> tuple[float, ...]:
    """The best :func:`selection_score` among the evaluations logged in ``eval_yardsticks.csv``
    (``(-inf,)`` without any; see :func:`best_logged`)."""
    return best_logged(path)[0]


def trial_objective(summary: dict[str, float]) -> float:
    """Optuna's objective (to minimise): mean time_to_usable, a not-usable start counting as ``horizon``."""
    return float(summary["time_to_usable"])
