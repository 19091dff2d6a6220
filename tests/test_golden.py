"""Every env id replays the trajectories recorded before the one-definition core (issue 21):
same observations, rewards, terminations, truncations and infos per seed (``tests/golden.py``)."""

from __future__ import annotations

import numpy as np
import pytest

import golden

DATA = np.load(golden.PATH)


@pytest.mark.parametrize("kind", ["single", "vector"])
@pytest.mark.parametrize("case", range(len(golden.CASES)), ids=[f"{c[0]}{c[1] or ''}" for c in golden.CASES])
def test_trajectories_unchanged(case: int, kind: str) -> None:
    env_id, kwargs, n1, n3 = golden.CASES[case]
    run = (golden.single if kind == "single" else golden.vector)(
        env_id, kwargs, n1 if kind == "single" else n3, 100 + case
    )
    for key in ("term", "trunc"):
        np.testing.assert_array_equal(run[key], DATA[f"{case}/{kind}/{key}"], err_msg=key)
    np.testing.assert_allclose(run["obs"], DATA[f"{case}/{kind}/obs"], rtol=1e-5, atol=1e-5, err_msg="obs")
    np.testing.assert_allclose(run["rew"], DATA[f"{case}/{kind}/rew"], rtol=1e-9, atol=1e-9, err_msg="reward")
    np.testing.assert_allclose(run["info"], DATA[f"{case}/{kind}/info"], rtol=1e-8, atol=1e-9, err_msg="info")
