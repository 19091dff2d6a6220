"""CraneParams (spec §2-3): defaults, derived constants, validation naming the bad field."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crane_env import CraneParams, simulate_commands, simulate_direct_start, torque_drive_plant
from crane_env.params import _NON_NEGATIVE, _POSITIVE

P = CraneParams()
FIELDS = [f.name for f in dataclasses.fields(CraneParams)]


def test_defaults_are_the_paper_and_calibrated_values():
    """spec §2's table, and spec §3's drive constants."""
    expected = {
        "m": 2000.0,
        "m1": 500.0,
        "J0": 557740.0,
        "J": 1551700.0,
        "l": 5.0,
        "l1": 10.0,
        "rho": 25.0,
        "g": 9.81,
        "M0": 25750.0,
        "b": 0.0,
        "b1": 0.0,
        "b2": 0.0,
        "u": 1083.6,
        "omega0": 0.0966,
        "omega_n": 0.0892,
        "c": 1.0e7,
        "Mk": 1.9e5,
        "sk": 0.29,
        "Omega": 2 * math.pi * 50,
        "tau_M": 0.02,
        "M_max": 1.9e5,
    }
    assert P.as_dict() == pytest.approx(expected)
    assert set(FIELDS) == set(expected)  # Mn (560290 N m) is deliberately not a parameter (spec §2)


def test_derived_constants():
    """k1, k2 and the reduced damping of spec §1; the matrices' structure."""
    assert P.k1 == pytest.approx((500 + 2000) * 9.81 * 25**2 / 10)
    assert P.k2 == pytest.approx(2000 * 9.81 * 25**2 / 5)
    p = P.replace(b=10.0, b1=20.0)
    assert p.b_red == pytest.approx(10.0 * 25**2 / 5**2) and p.b1_red == pytest.approx(20.0 * 25**2 / 10**2)
    Mq, Bq, Kq = P.matrices()
    np.testing.assert_array_equal(Mq, np.diag([P.J0, P.J, P.m1 * P.rho**2, P.m * P.rho**2]))
    np.testing.assert_allclose(Kq, Kq.T)
    np.testing.assert_allclose(Kq @ np.ones(4), 0.0, atol=1e-6)  # a rigid rotation stores no energy
    np.testing.assert_array_equal(Bq, 0.0)  # undamped by default
    assert np.all(np.linalg.eigvalsh(Kq)[1:] > 0)


def test_frozen_hashable_and_replace():
    """Immutable (usable as a cache key); replace validates and rejects unknown names."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        P.c = 1.0  # type: ignore[misc]
    assert hash(P) == hash(CraneParams()) and P == CraneParams()
    q = P.replace(c=2e7)
    assert q.c == 2e7 and P.c == 1e7 and q != P
    with pytest.raises(ValueError, match=r"unknown CraneParams field.*Mn"):
        P.replace(Mn=560290.0)
    with pytest.raises(ValueError, match=r"CraneParams\.c must be positive"):
        P.replace(c=-1.0)
    assert torque_drive_plant(q) is torque_drive_plant(P.replace(c=2e7))  # cached per parameter set


def test_ints_become_floats():
    p = CraneParams(m=2000, l=5)
    assert isinstance(p.m, float) and isinstance(p.l, float)


@pytest.mark.parametrize("name", FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "heavy", None])
def test_non_finite_or_non_numeric_values_name_the_field(name, bad):
    with pytest.raises(ValueError, match=rf"CraneParams\.{name}\b"):
        CraneParams(**{name: bad})


@pytest.mark.parametrize("name", _POSITIVE)
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_positive_fields(name, bad):
    with pytest.raises(ValueError, match=rf"CraneParams\.{name} must be positive"):
        CraneParams(**{name: bad})


@pytest.mark.parametrize("name", _NON_NEGATIVE)
def test_non_negative_fields(name):
    with pytest.raises(ValueError, match=rf"CraneParams\.{name} must be non-negative"):
        CraneParams(**{name: -1e-9})
    assert getattr(CraneParams(**{name: 0.0}), name) == 0.0


def test_every_field_is_checked():
    """Each field is either positive-only, non-negative or informative-but-finite: none is unchecked."""
    assert set(_POSITIVE) | set(_NON_NEGATIVE) == set(FIELDS)


@pytest.mark.parametrize("changes,field", [({"M0": 1.9e5}, "M0.*Mk"), ({"M_max": 2e4}, "M0.*M_max")])
def test_load_must_be_holdable(changes, field):
    """M0 below the motor's breakdown torque and the drive's limit, else no start-up is possible."""
    with pytest.raises(ValueError, match=field):
        CraneParams(**changes)


def test_simulators_name_bad_arguments():
    with pytest.raises(ValueError, match="h must be positive"):
        simulate_direct_start(P, 1.0, 0.0)
    with pytest.raises(ValueError, match="t_end must be positive"):
        simulate_direct_start(P, -1.0, 1e-3)
    with pytest.raises(ValueError, match=r"t_end .* whole number of steps"):
        simulate_direct_start(P, 1.0005, 1e-3)
    with pytest.raises(ValueError, match="dt must be positive"):
        torque_drive_plant(P, dt=math.nan)
    with pytest.raises(ValueError, match="commands must be finite"):
        simulate_commands(P, np.array([0.0, math.nan]))
