"""The tasks of the slewing crane (spec §4, §8), one module each behind :class:`~.base.Task`.

=========  ==========================  ======================================================
name       env ids                     task
=========  ==========================  ======================================================
start      ``SlewCrane-v0``            the anti-sway start-up, :class:`~.start.StartTask`
stop       ``SlewCraneStop-v0``        braking to rest, :class:`~.stop.StopTask`
move       ``SlewCraneMove-v0``        the point-to-point slew, :class:`~.move.MoveTask`
manual     ``SlewCraneManual-v0``      manual mode: an operator's set-point, :class:`~.manual.ManualTask`
=========  ==========================  ======================================================
"""

from __future__ import annotations

import dataclasses
from typing import Any

from .base import ObsEntry, Task, TaskRows
from .manual import ManualTask
from .move import MoveTask
from .start import StartTask
from .stop import StopTask

#: The tasks by name.
TASKS: dict[str, type[Task]] = {"start": StartTask, "stop": StopTask, "move": MoveTask, "manual": ManualTask}
START = StartTask()


def make_task(task: Task | str | None = None, **kwargs: Any) -> Task:
    """A :class:`Task` from itself, a name of :data:`TASKS` (with its arguments) or ``None`` (the
    start-up); ``ValueError`` naming an unknown task or argument."""
    if task is None:
        task = "start"
    if isinstance(task, Task):
        if kwargs:
            raise ValueError(f"task arguments {sorted(kwargs)} need a task name, not a Task instance")
        return task
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose from {', '.join(TASKS)}")
    cls = TASKS[task]
    known = [f.name for f in dataclasses.fields(cls)] if dataclasses.is_dataclass(cls) else []
    unknown = sorted(set(kwargs) - set(known))
    if unknown:
        takes = f"its arguments: {', '.join(known)}" if known else "it takes none"
        raise ValueError(f"unknown argument(s) {', '.join(map(repr, unknown))} for task {task!r}; {takes}")
    return cls(**kwargs)


__all__ = [
    "START",
    "TASKS",
    "ManualTask",
    "MoveTask",
    "ObsEntry",
    "StartTask",
    "StopTask",
    "Task",
    "TaskRows",
    "make_task",
]
