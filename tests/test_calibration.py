"""The random-policy collision rate used to calibrate the task pairs."""

from __future__ import annotations

import pytest

from mcb_maniskill.calibration import random_collision_rate


def test_random_policy_rate_is_seeded_and_counts_episodes():
    rate, episodes = random_collision_rate("MCBNav-v0", layouts=1, steps=120)
    assert 0 < rate < 1 and episodes >= 1  # random driving collides within 120 steps
    assert random_collision_rate("MCBNav-v0", layouts=1, steps=120) == (rate, episodes)


def test_bad_counts_are_refused():
    with pytest.raises(ValueError, match="must be >= 1"):
        random_collision_rate("MCBNav-v0", layouts=0, steps=10)
