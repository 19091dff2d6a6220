"""The one table of the classical controllers: what each is, where it is reported, what it may teach.

Every list of baselines elsewhere is derived from :data:`CONTROLLER_TABLE`, in its order:

===========================  ====================================================================
:data:`BASELINES`            the default reports (``evaluate.py``, a run's final evaluation)
:data:`EXTRA_BASELINES`      built on request (``make_baseline``, ``--controllers``), not by default
:data:`PER_PLANT_BASELINES`  the per-plant report's (``evaluate.py`` on a random or informed env)
:func:`teachers`             the demonstration starts' teachers, the residual policies' bases
                             (``teaches``) and the kick-start's DAgger teachers (``feedback`` too)
===========================  ====================================================================

A new controller is one row here (and its class); nothing else lists it by hand. A row whose
manual-mode design (spec §10, :mod:`~agents.baselines.manual`) is another class than its cycles' names
that class's factory in ``manual``; :meth:`ControllerSpec.build` (what :func:`make_baseline` calls)
picks the factory of the task.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from crane_env import CraneParams
from crane_env.tasks import TASKS, Task, make_task

from ..base import Controller
from .adaptive import AdaptiveTracking
from .direct import make_direct
from .lqr import LQRController
from .manual import Replan, SetPointLQR, SetPointSpeed
from .optimal import OptimalPlan
from .ramp import Ramp
from .shapers import ShapedSpeedController
from .tracking import RobustTracking, TrackingPlan

#: Where a controller is reported: ``default`` every report (the default evaluation and the
#: per-plant report), ``per_plant`` the per-plant report only, ``extra`` none (on request only).
REPORTS = ("default", "per_plant", "extra")
#: The tasks of :mod:`crane_env.tasks` by name.
ALL_TASKS = tuple(TASKS)
#: The automatic cycles (spec §4, §8): a controller's tasks by default (manual mode's controllers say so).
CYCLE_TASKS = ("start", "stop", "move")
#: Manual mode (spec §10).
MANUAL = "manual"
#: The cycles and manual mode: the tasks of a row with a ``manual`` design.
WITH_MANUAL = (*CYCLE_TASKS, MANUAL)


@dataclass(frozen=True)
class ControllerSpec:
    """One classical controller of the table.

    Attributes:
        name: its name (``--controllers``, ``make_baseline``, the reports' rows).
        factory: ``(design params, **kwargs) -> controller``; a factory that is not the class
            names its class in ``controller_class``.
        tasks: the tasks it has a design for (:func:`supports`).
        report: where it is reported by default, one of :data:`REPORTS`.
        teaches: whether it may lead a training run: a demonstration starts' teacher
            (:mod:`agents.demo_starts`) or a residual policy's base (:mod:`agents.residual`), i.e.
            its commands drive the env's torque (not ``direct``'s induction-motor start).
        feedback: whether it is a state feedback (a label for any visited state): a kick-start's
            DAgger teacher (:mod:`agents.kickstart`) if it also ``teaches``.
        manual: the factory of its manual-mode design (spec §10) when that is another class than
            ``factory``'s (``None``: none, or ``factory`` builds it); ``tasks`` then names ``"manual"``.
    """

    name: str
    factory: Callable[..., Controller]
    tasks: tuple[str, ...] = CYCLE_TASKS
    report: str = "default"
    teaches: bool = True
    feedback: bool = True
    manual: Callable[..., Controller] | None = None

    def __post_init__(self) -> None:
        if self.report not in REPORTS:
            raise ValueError(f"{self.name}: report must be one of {REPORTS}, got {self.report!r}")
        unknown = sorted(set(self.tasks) - set(ALL_TASKS))
        if unknown:
            raise ValueError(f"{self.name}: unknown tasks {unknown}")
        if self.manual is not None and MANUAL not in self.tasks:
            raise ValueError(f"{self.name}: a manual design without {MANUAL!r} among its tasks")

    def build(self, params: CraneParams | None = None, **kwargs) -> Controller:
        """The controller of the task in ``kwargs`` (the start-up's by default), designed for ``params``:
        ``manual``'s for manual mode where the row has one, else ``factory``'s."""
        manual = self.manual is not None and make_task(kwargs.get("task")).name == MANUAL
        return (self.manual if manual else self.factory)(params, **kwargs)

    @property
    def manual_class(self) -> type | None:
        """The class ``manual`` builds (``None``: no separate manual-mode design)."""
        return None if self.manual is None else getattr(self.manual, "controller_class", self.manual)

    @property
    def controller_class(self) -> type:
        """The class the factory builds (``direct``'s factory builds one per task: the factory)."""
        return getattr(self.factory, "controller_class", self.factory)


def _shaped(kind: str, cls: type = ShapedSpeedController) -> Callable[..., Controller]:
    def make(params: CraneParams | None = None, **kwargs) -> Controller:
        return cls(kind, params, **kwargs)

    make.controller_class = cls  # type: ignore[attr-defined]
    return make


#: Every classical controller, in reporting order.
CONTROLLER_TABLE: tuple[ControllerSpec, ...] = (
    ControllerSpec(
        "direct",
        make_direct,
        WITH_MANUAL,
        teaches=False,
        feedback=False,
        manual=_shaped("direct", SetPointSpeed),
    ),
    ControllerSpec("ramp", Ramp, feedback=False),
    ControllerSpec("zv", _shaped("zv"), WITH_MANUAL, manual=_shaped("zv", SetPointSpeed)),
    ControllerSpec("zvd", _shaped("zvd"), WITH_MANUAL, manual=_shaped("zvd", SetPointSpeed)),
    ControllerSpec("ei", _shaped("ei")),
    ControllerSpec("lqr", LQRController, WITH_MANUAL, manual=SetPointLQR),
    ControllerSpec("optimal", OptimalPlan, feedback=False),
    ControllerSpec("replan", Replan, (MANUAL,)),
    ControllerSpec("tracking", TrackingPlan, report="per_plant"),
    ControllerSpec("robust", RobustTracking, report="per_plant"),
    ControllerSpec("adaptive", AdaptiveTracking, tasks=("start", "stop"), report="per_plant"),
)
#: The table by name.
CONTROLLER_SPECS: dict[str, ControllerSpec] = {s.name: s for s in CONTROLLER_TABLE}

#: Baseline names in reporting order, with their factories ``(design params, **kwargs) -> controller``
#: (:meth:`ControllerSpec.build`: the task's design).
BASELINES: dict[str, Callable[..., Controller]] = {
    s.name: s.build for s in CONTROLLER_TABLE if s.report == "default"
}
#: Baselines that are built on request (``make_baseline``) but not part of the default reports.
EXTRA_BASELINES: dict[str, Callable[..., Controller]] = {
    s.name: s.build for s in CONTROLLER_TABLE if s.report != "default"
}
#: Every baseline ``make_baseline`` builds: the default ones, then the extra ones.
ALL_BASELINES: dict[str, Callable[..., Controller]] = {**BASELINES, **EXTRA_BASELINES}
#: The baselines of a per-plant report, in reporting order (those the task supports): the
#: default ones and the LP plan with LQR feedback (tracking, robust, adaptive).
PER_PLANT_BASELINES: tuple[str, ...] = tuple(
    s.name for s in CONTROLLER_TABLE if s.report in ("default", "per_plant")
)


def teachers(feedback: bool = False) -> tuple[str, ...]:
    """The baselines that may teach (``teaches``), in table order; ``feedback``: only the state
    feedbacks among them (a kick-start's DAgger teachers)."""
    return tuple(s.name for s in CONTROLLER_TABLE if s.teaches and (s.feedback or not feedback))


def make_baseline(name: str, params: CraneParams | None = None, **kwargs) -> Controller:
    """One baseline by name, designed for ``params`` (nominal by default).

    Args:
        name: a name of :data:`ALL_BASELINES`.
        params: the design parameters (nominal by default).
        **kwargs: the controller's (``task``, ``theta``, ``sensors``, ...).

    Raises:
        ValueError: for an unknown name, or a task the controller has no design for.
    """
    if name not in ALL_BASELINES:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(ALL_BASELINES)}")
    spec, task = CONTROLLER_SPECS[name], make_task(kwargs.get("task")).name
    if task not in spec.tasks:  # (before a design that would fail on the task less clearly)
        raise ValueError(f"controller {name!r} supports the tasks {', '.join(spec.tasks)}, not {task!r}")
    return spec.build(params, **kwargs)


def design_kwargs(name: str, measured: bool) -> dict:
    """The extra design arguments of baseline ``name`` designed from ``measured`` parameters (an
    informed env's plant) or not: ``{"measured": True}`` for the baselines that use it (their
    ``takes_measured``; ``adaptive``'s fit stays within the measurement's errors), else none."""
    cls = CONTROLLER_SPECS[name].controller_class
    return {"measured": True} if measured and getattr(cls, "takes_measured", False) else {}


def supports(name: str, task: Task | str | None = None) -> bool:
    """Whether the baseline ``name`` has a design for ``task`` (the start-up by default)."""
    return make_task(task).name in CONTROLLER_SPECS[name].tasks


def make_baselines(
    params: CraneParams | None = None, names: Iterable[str] | None = None, **kwargs
) -> dict[str, Controller]:
    """The baselines ``names`` (by default every default one the task in ``kwargs`` supports),
    designed for ``params``, as ``{name: controller}``."""
    if names is None:
        names = [n for n in BASELINES if supports(n, kwargs.get("task"))]
    return {n: make_baseline(n, params, **kwargs) for n in names}
