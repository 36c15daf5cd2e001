"""Workspace sampling: seeded, feasible, on the plant's equilibrium, envelope of the right size."""

from __future__ import annotations

import numpy as np
import pytest

from qpsoft.errors import InputError
from qpsoft.sim.workspace import MODES, envelope, sample_pressures, sample_workspace


@pytest.fixture(scope="module")
def samples():
    return sample_workspace(400, seed=0)


def test_samples_are_feasible_and_reproducible(samples) -> None:
    assert samples.failed == 0 and len(samples.positions) == 400
    assert np.all((samples.arm_pressures_Pa >= 0) & (samples.arm_pressures_Pa <= 3e5))
    assert np.all(np.abs(samples.theta_rot) <= np.radians(135) + 1e-12)
    again = sample_workspace(40, seed=0)
    assert np.array_equal(again.T_world_ee, samples.T_world_ee[:40])
    other = sample_workspace(40, seed=1)
    assert not np.array_equal(other.T_world_ee, again.T_world_ee)


def test_envelope_is_of_the_papers_order(samples) -> None:
    env = envelope(samples)
    # Fig. 3(a): ~1100 mm lateral x 890 mm longitudinal; a 400-sample run is a loose check only
    assert 800 < env["lateral_mm"] < 1300
    assert 600 < env["longitudinal_mm"] < 1000
    assert env["z_max_mm"] < 770  # cannot exceed the fully extended arm


@pytest.mark.parametrize("mode", MODES)
def test_pressure_modes_stay_in_range(mode) -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = sample_pressures(rng, mode, 4, 0.0, 3e5)
        assert p.shape == (16,) and np.all((p >= 0) & (p <= 3e5))


def test_bad_arguments() -> None:
    with pytest.raises(InputError):
        sample_workspace(0)
    with pytest.raises(InputError):
        sample_workspace(5, modes=("everywhere",))
