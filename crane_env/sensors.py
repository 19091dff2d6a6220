"""What the controller measures (spec §9): the sensor models and the plant measurement.

The envs compute every quantity of an episode from the true plant state; the *observation* is
what the crane's sensors make of it. Two pieces, both options of every env (single and vector):

* **Sensors** (``sensors="ideal"`` or ``"realistic"``, or a :class:`SensorConfig`): ideal sensors
  (the default) observe the state exactly and at once. Realistic ones (spec §9) measure

  ===========================  ====================================================================
  quantity                     measurement (white noise, independent per control step)
  ===========================  ====================================================================
  rope angles ``nu1``, ``nu``  camera/inclinometer: ``sigma(nu1) = rope_noise / l1``, ``sigma(nu) =
                               rope_noise / l`` (``rope_noise`` = 1 cm at the rope's end); the
                               offsets ``d_g = l1 nu1``, ``d_p = l1 nu1 + l nu`` from the same readings
  rope rates ``nu1'``, ``nu'``  the measured angles differentiated by a first-order filtered
                               derivative ``r_k = a r_(k-1) + (1 - a)(nu_k - nu_(k-1))/dt``,
                               ``a = exp(-dt / rate_filter)`` (``rate_filter`` = 0.1 s; 0: the plain
                               difference): stationary noise ``sigma(nu) (1 - a)/dt sqrt(2/(1 + a))``
                               (8.8 ``sigma(nu)`` per second at the defaults) and a lag of about
                               ``rate_filter``
  speeds ``beta'``, ``alpha'``   encoders: ``sigma = speed_noise omega*`` (0.2 %)
  torques ``M``, ``Mc``         known to the drive: ``sigma = torque_noise M_max`` (1 %)
  the move's remaining angle   the slewing encoder: exact
  ===========================  ====================================================================

  and every reading arrives ``delay`` control periods late (1: 50 ms): the observation after step
  ``k`` is the measurement of the state after step ``k - delay``. The first ``delay``
  observations of an episode repeat the measurement of its start (the sensors ran before it, on a
  plant at rest or slewing steadily, whose rates they know). Rewards, terminations, infos and
  yardsticks stay those of the true state. The noise is drawn from a generator of its own, seeded
  by ``reset(seed=...)``, so that the plant an env draws does not depend on its sensors.

* **The plant measurement** (``informed=True``; ``SlewCraneInformed-v0``): what the crane knows of
  its plant (spec §9): the rope lengths ``l``, ``l1`` and the outreach ``rho`` to within
  ``length_error`` (1 %), the masses ``m``, ``m1`` to within ``mass_error`` (5 %; uniform errors
  drawn once per episode), not the stiffness ``c``. :func:`measure_plant` gives the measured
  :class:`~crane_env.params.CraneParams` (``env.unwrapped.measured_params``; classical
  controllers are designed from it), :func:`plant_entries` the five observation entries appended
  to the task's (:data:`PLANT_ENTRIES`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .core.layout import NU_RATE_SCALE, NU_SCALE, O_NU, O_NU1, O_NU1D, O_NUD, O_SPEED, O_ZG, O_ZP, O_ZS
from .metrics import OFFSET_TOL, SPEED_TOL
from .params import DEFAULT_PARAMS, CraneParams

__all__ = [
    "IDEAL",
    "PLANT_ENTRIES",
    "REALISTIC",
    "SensorConfig",
    "Sensors",
    "make_sensors",
    "measure_plant",
    "plant_entries",
    "plant_from_entries",
    "rate_noise_gain",
    "reading_sigmas",
]


@dataclass(frozen=True)
class SensorConfig:
    """The sensors' figures (spec §9); all zero / ``None`` is ideal sensing.

    Attributes:
        rope_noise: standard deviation of the rope angles' readings as a distance at the rope's
            end [m] (``sigma(nu1) = rope_noise / l1``, ``sigma(nu) = rope_noise / l``).
        speed_noise: standard deviation of the encoders' speeds, as a fraction of ``omega*``.
        torque_noise: standard deviation of the drive and elastic torques, as a fraction of ``M_max``.
        delay: latency of every reading [control periods].
        rate_filter: time constant [s] of the filtered derivative that gives the rope rates from
            the measured angles (0: their plain difference); ``None``: the rates are read exactly.
        length_error: relative error bound of the measured ``l``, ``l1``, ``rho`` (informed envs).
        mass_error: relative error bound of the measured ``m``, ``m1`` (informed envs).
    """

    rope_noise: float = 0.0
    speed_noise: float = 0.0
    torque_noise: float = 0.0
    delay: int = 0
    rate_filter: float | None = None
    length_error: float = 0.01
    mass_error: float = 0.05

    def __post_init__(self) -> None:
        for name in ("rope_noise", "speed_noise", "torque_noise", "length_error", "mass_error"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"sensors: {name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name in ("length_error", "mass_error"):
            if getattr(self, name) >= 0.5:
                raise ValueError(
                    f"sensors: {name} must be below 0.5 (a relative error bound), got {getattr(self, name)!r}"
                )
        d = self.delay
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or not 0 <= d <= 100:
            raise ValueError(
                f"sensors: delay must be an integer number of control periods in [0, 100], got {d!r}"
            )
        object.__setattr__(self, "delay", int(d))
        f = self.rate_filter
        if f is not None:
            if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) or f < 0:
                raise ValueError(f"sensors: rate_filter must be a time constant >= 0 [s] or None, got {f!r}")
            object.__setattr__(self, "rate_filter", float(f))

    @property
    def ideal(self) -> bool:
        """Whether these sensors observe the state exactly and at once (the observation is the ideal one)."""
        return (
            not (self.rope_noise or self.speed_noise or self.torque_noise or self.delay)
            and self.rate_filter is None
        )

    def rate_gain(self, dt: float) -> float:
        """The filter coefficient ``a = exp(-dt / rate_filter)`` (0 for the plain difference)."""
        return 0.0 if not self.rate_filter else math.exp(-dt / self.rate_filter)


#: Ideal sensors: the observation is the state's (the default of every env).
IDEAL = SensorConfig()
#: spec §9's realistic sensors.
REALISTIC = SensorConfig(rope_noise=0.01, speed_noise=0.002, torque_noise=0.01, delay=1, rate_filter=0.1)
_NAMED = {"ideal": IDEAL, "realistic": REALISTIC}
_FIELDS = tuple(f.name for f in dataclasses.fields(SensorConfig))


def make_sensors(value: Any) -> SensorConfig:
    """The ``sensors`` argument as a :class:`SensorConfig`: ``None`` or ``"ideal"``, ``"realistic"``, a
    :class:`SensorConfig`, or a mapping of its fields over the realistic figures (e.g.
    ``{"rope_noise": 0.02}``; ``{"kind": "ideal", ...}`` starts from the ideal ones).

    Raises:
        ValueError: naming the bad name, key or value.
    """
    if value is None:
        return IDEAL
    if isinstance(value, SensorConfig):
        return value
    if isinstance(value, str):
        if value not in _NAMED:
            raise ValueError(
                f"sensors must be one of {sorted(_NAMED)}, a SensorConfig or a dict of its fields, "
                f"got {value!r}"
            )
        return _NAMED[value]
    if isinstance(value, Mapping):
        fields = dict(value)
        base = fields.pop("kind", "realistic")
        if base not in _NAMED:
            raise ValueError(f"sensors['kind'] must be one of {sorted(_NAMED)}, got {base!r}")
        unknown = sorted(set(fields) - set(_FIELDS))
        if unknown:
            raise ValueError(f"unknown sensors key(s) {unknown}; valid: {['kind', *_FIELDS]}")
        return dataclasses.replace(_NAMED[base], **fields)
    raise ValueError(
        f"sensors must be 'ideal', 'realistic', a SensorConfig or a dict of its fields, got {value!r}"
    )


def rate_noise_gain(config: SensorConfig, dt: float) -> float:
    """The stationary standard deviation of the measured rope rates per unit angle noise [1/s]:
    ``(1 - a)/dt sqrt(2/(1 + a))`` (the filtered derivative of white noise; ``sum h_k^2 = 2/(1 + a)``
    for its impulse response ``h_0 = 1``, ``h_k = -(1 - a) a^(k-1)``)."""
    a = config.rate_gain(dt)
    return (1.0 - a) / dt * math.sqrt(2.0 / (1.0 + a))


def reading_sigmas(config: SensorConfig, p: CraneParams, target_speed: float) -> np.ndarray:
    """The standard deviations ``(6,)`` of the white-noise readings of output rows 0-5 (``beta'/w``,
    ``alpha'/w``, ``M/M_max``, ``Mc/M_max``, ``nu1/0.1``, ``nu/0.1``) in those rows' units, on the
    plant ``p`` at the target speed ``w`` (what :class:`Sensors` draws; the observer's model of it)."""
    speed = config.speed_noise * p.omega_star / target_speed
    return np.array(
        [
            speed,
            speed,
            config.torque_noise,
            config.torque_noise,
            config.rope_noise / (p.l1 * NU_SCALE),
            config.rope_noise / (p.l * NU_SCALE),
        ]
    )


# --------------------------------------------------------------------------- plant measurement
#: The informed observation's entries: name, parameter, and the range mapped to [-1, 1] (spec §9's
#: plant spread); the entries are clipped to +-PLANT_BOUND.
PLANT_ENTRIES: tuple[tuple[str, str, float, float], ...] = (
    ("payload_rope_length", "l", 3.0, 8.0),
    ("gripper_rope_length", "l1", 6.0, 15.0),
    ("outreach", "rho", 15.0, 35.0),
    ("payload_mass", "m", 1000.0, 3000.0),
    ("gripper_mass", "m1", 250.0, 1000.0),
)
PLANT_BOUND = 3.0
_LENGTHS, _MASSES = ("l", "l1", "rho"), ("m", "m1")
_PLANT_LO = np.array([lo for *_, lo, _ in PLANT_ENTRIES])
_PLANT_HALF = np.array([(hi - lo) / 2 for *_, lo, hi in PLANT_ENTRIES])


def measure_plant(
    p: CraneParams,
    rng: np.random.Generator,
    config: SensorConfig = REALISTIC,
    design: CraneParams = DEFAULT_PARAMS,
) -> CraneParams:
    """The plant as the crane measures it: ``l``, ``l1``, ``rho`` of ``p`` times ``1 + U(-e_l, e_l)``,
    ``m``, ``m1`` times ``1 + U(-e_m, e_m)`` (``config.length_error``, ``mass_error``; five draws
    from ``rng``), every other field (``c`` included: not measured) from ``design``."""
    e = rng.uniform(-1.0, 1.0, 5)
    err = (config.length_error,) * 3 + (config.mass_error,) * 2
    names = _LENGTHS + _MASSES
    values = {k: getattr(p, k) * (1.0 + ei * ek) for k, ei, ek in zip(names, e, err, strict=True)}
    return dataclasses.replace(design, **values)


def plant_entries(measured: CraneParams) -> np.ndarray:
    """The informed observation's entries ``(5,)`` float32 of a measured plant (:data:`PLANT_ENTRIES`:
    ``2 (v - lo)/(hi - lo) - 1``, clipped to +-:data:`PLANT_BOUND`)."""
    v = np.array([getattr(measured, k) for _, k, _, _ in PLANT_ENTRIES])
    return np.clip((v - _PLANT_LO) / _PLANT_HALF - 1.0, -PLANT_BOUND, PLANT_BOUND).astype(np.float32)


def plant_from_entries(entries: np.ndarray, design: CraneParams = DEFAULT_PARAMS) -> CraneParams:
    """The measured plant read back from an informed observation's entries (the inverse of
    :func:`plant_entries` within float32; every other field from ``design``, as :func:`measure_plant`).

    Raises:
        ValueError: for entries that are not :data:`PLANT_ENTRIES`' five finite numbers, or that sit
            on the clip bound (the measured value is then not known).
    """
    e = np.asarray(entries, dtype=np.float64).reshape(-1)
    if e.shape != (len(PLANT_ENTRIES),) or not np.all(np.isfinite(e)):
        raise ValueError(
            f"plant entries must be {len(PLANT_ENTRIES)} finite numbers, got {np.shape(entries)}"
        )
    if np.any(np.abs(e) >= PLANT_BOUND):
        raise ValueError(
            f"plant entries {e.tolist()} reach the clip bound +-{PLANT_BOUND}: "
            "the measured plant is not known"
        )
    v = (e + 1.0) * _PLANT_HALF + _PLANT_LO
    fields = {k: float(x) for (_, k, _, _), x in zip(PLANT_ENTRIES, v, strict=True)}
    return dataclasses.replace(design, **fields)


# --------------------------------------------------------------------------- the sensors
class Sensors:
    """Realistic sensing of ``n`` envs: measured output rows from the true ones (batched).

    The envs' output rows (:func:`crane_env.core.layout.outputs`, rows on the first axis, envs on the
    second) go in; the same layout comes out, with the observation's rows (0-10 and the task's
    extra observation rows ``extra``) replaced by their measurement ``delay`` steps ago. Holds the
    per-env noise scales (:meth:`set_plants`), the rate filters' states and the delay line.

    Args:
        config: the figures (not ideal).
        n: number of envs.
        dt: control period [s].
        rows: number of output rows of the observation's layout (``N_OUT`` + the task's extra
            observation rows; rows 11 to ``N_OUT - 1`` are not observed and stay zero).
        extra: the task's extra observation rows (exact, delayed only).
    """

    def __init__(
        self, config: SensorConfig, n: int, dt: float, rows: int, extra: tuple[int, ...] = ()
    ) -> None:
        self.config, self.n, self.dt, self.n_rows = config, n, dt, rows
        self._a = config.rate_gain(dt)
        self._rows = np.array([*range(O_ZP + 1), *extra], dtype=np.intp)
        self._line = np.zeros((config.delay + 1, rows, n))  # the delay line: slot k % (delay+1) = step k's
        self._slot = 0
        self._sig = np.zeros(
            (6, n)
        )  # row-unit noise scales of speed, motor speed, M, Mc, nu1, nu (set_plants)
        self._rope = config.rope_noise / OFFSET_TOL  # offsets' noise per unit draw, in their rows' units
        self._angle = np.zeros((2, n))  # the last measured rope angles [rad]
        self._rate = np.zeros((2, n))  # the filtered rates [rad/s]

    def set_plants(self, idx: np.ndarray, params: list[CraneParams], target_speeds: np.ndarray) -> None:
        """The noise scales of envs ``idx`` for their plants and target speeds ``w``
        (:func:`reading_sigmas`)."""
        self._sig[:, idx] = np.array(
            [reading_sigmas(self.config, p, float(w)) for p, w in zip(params, target_speeds, strict=True)]
        ).T

    def _measure(
        self, R: np.ndarray, idx: np.ndarray | slice, rng: np.random.Generator, start: bool
    ) -> np.ndarray:
        """One measurement ``(rows, len(idx))`` of the true rows ``R`` of envs ``idx``; updates the
        rate filters (``start``: set them to the true rates: the sensors ran before the episode)."""
        u = rng.standard_normal((6, R.shape[1]))  # unit draws: speed, motor speed, M, Mc, nu1, nu
        out = np.zeros((self._line.shape[1], R.shape[1]))
        out[self._rows] = R[self._rows]
        out[O_SPEED : O_NU + 1] += u * self._sig[:, idx]
        out[O_ZS] += u[0] * self._sig[0, idx] / SPEED_TOL  # (the speed's zoom: the same reading)
        out[O_ZG] += self._rope * u[4]  # d_g = l1 nu1: rope_noise per unit draw
        out[O_ZP] += self._rope * (u[4] + u[5])  # d_p = l1 nu1 + l nu, from the same readings
        if self.config.rate_filter is not None:
            angle = out[O_NU1 : O_NU + 1] * NU_SCALE
            if start:
                rate = R[O_NU1D : O_NUD + 1] * NU_RATE_SCALE
            else:
                rate = self._a * self._rate[:, idx] + (1.0 - self._a) / self.dt * (
                    angle - self._angle[:, idx]
                )
            self._angle[:, idx], self._rate[:, idx] = angle, rate
            out[O_NU1D : O_NUD + 1] = rate / NU_RATE_SCALE
        return out

    def reset(self, idx: np.ndarray, R: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Start the episodes of envs ``idx`` at the true rows ``R`` ``(rows, len(idx))``: their
        measurement (returned), which fills their delay line."""
        m = self._measure(R, idx, rng, start=True)
        self._line[:, :, idx] = m
        return m

    def step(self, R: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The observed rows ``(rows, n)`` after a step whose true rows are ``R``: the measurement
        of ``delay`` steps ago (a new array)."""
        m = self._measure(R, slice(None), rng, start=False)
        d = self.config.delay
        if d == 0:
            return m
        self._slot = (self._slot + 1) % (d + 1)
        self._line[self._slot] = m
        return self._line[(self._slot + 1) % (d + 1)].copy()  # (the oldest slot: step k - delay)
