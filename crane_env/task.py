"""Deprecated: the names of the former ``crane_env.task`` module, now in :mod:`crane_env.core`.

Kept so that code written against it runs unchanged; new code imports from :mod:`crane_env.core`'s
modules (``layout``, ``observation``, ``reward``, ``maps``, ``episode``).
"""

from __future__ import annotations

import numpy as np

from .core.episode import (  # noqa: F401
    C_SPREAD,
    DEFAULT_PARAM_RANGES,
    OPTION_KEYS,
    check_param_ranges,
    check_target_speed,
    default_param_ranges,
    episode_setup,
    merge_param_ranges,
    positive,
    real_array,
)
from .core.layout import (  # noqa: F401
    N_LINEAR,
    N_OSC,
    N_OUT,
    NU_RATE_SCALE,
    NU_SCALE,
    O_DG,
    O_DP,
    O_M,
    O_MC,
    O_MCN,
    O_NU,
    O_NU1,
    O_NU1D,
    O_NUD,
    O_OSC,
    O_SPEED,
    O_ZC,
    O_ZG,
    O_ZP,
    O_ZS,
    OBS_DIM,
    OBS_ENTRIES,
    OBS_HIGH,
    OBS_NAMES,
    OSC_LIN_SCALE,
    SWAY_LIMIT,
    n_outputs,
    obs_dim,
    obs_high,
    observed_outputs,
    oscillation_coordinates,
    oscillation_reference_energy,
    output_rows,
    outputs,
)
from .core.maps import TaskMaps, task_maps  # noqa: F401
from .core.observation import observation, state_from_observation  # noqa: F401
from .core.reward import RewardConfig, reward, reward_from_outputs, reward_rows_read  # noqa: F401
from .core.step import sway_exceeded as _sway_exceeded


def sway_exceeded(y):
    """Whether ``|nu1|`` or ``|nu|`` of outputs ``y`` ``(..., n_outputs)`` is past the sway limit
    (batched, as the old ``crane_env.task.sway_exceeded``; :func:`crane_env.core.step.sway_exceeded`
    on their rows)."""
    y = np.asarray(y, dtype=np.float64)
    return np.asarray(_sway_exceeded(output_rows(y[..., : O_NU + 1]))).reshape(y.shape[:-1])
