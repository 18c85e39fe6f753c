"""The hard task pair's layout families: denser, with dead ends, and crossable only
through narrow passages that still fit the robot."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tasks.geometry import has_distant_partner, point_clearance, polygon_edges
from tasks.scenes import (
    DENSE_BASE_SHAPES,
    DENSE_FILL_CLEARANCE,
    FAMILIES,
    NARROW_GAP,
    SPARSE_HARD_OBSTACLES,
    SPARSE_HARD_UNSEEN_OBSTACLES,
    WIDE_FILL_CLEARANCE,
)

ROBOT_RADIUS, SPAWN_MARGIN, HALF = 0.18, 0.12, 3.5
QUARTER = np.array([[0, -1], [1, 0]])  # a quarter-turn about the arena centre
DIVIDERS = {
    "hard": "divider",
    "hard_unseen": "corridor_divider",
    "dense_hard": "divider",
    "dense_hard_unseen": "corridor_divider",
    "wide_dense_hard": "divider",
    "wide_dense_hard_unseen": "corridor_divider",
    "sparse_hard": "divider",
    "sparse_hard_unseen": "corridor_divider",
}


def layouts(family: str, seeds=range(4)):
    return [FAMILIES[family](np.random.default_rng([seed, 0]), HALF) for seed in seeds]


@pytest.mark.parametrize("family", DIVIDERS)
def test_one_free_region_reaches_across_the_dividers(family):
    """The spawn region is one connected component, so free points on both sides of a
    divider prove that start/goal pairs across it are joined through its passage. Dense
    clutter can cut a strip off behind a passage, but rarely: in 14 of 16 layouts the
    region reaches across both dividers, and across at least one in all."""
    crossed = []
    for layout in layouts(family, range(16)):
        free = layout.free_points(ROBOT_RADIUS, SPAWN_MARGIN)
        assert has_distant_partner(free, 3.5).any()  # a start/goal pair 3.5 m apart
        dividers = [o for o in layout.obstacles if o.kind == DIVIDERS[family]]
        assert len(dividers) == 2
        sides = []
        for divider in dividers:
            points = np.concatenate(divider.polygons)
            axis = int(np.argmin(np.ptp(points, axis=0)))  # the divider's thin direction
            centre = points[:, axis].mean()
            below, above = free[:, axis] < centre - 0.3, free[:, axis] > centre + 0.3
            sides.append(below.any() and above.any())
        crossed.append(sum(sides))
    assert min(crossed) >= 1 and crossed.count(2) >= 14


@pytest.mark.parametrize("family", DIVIDERS)
def test_each_divider_has_one_narrow_passage_wider_than_the_robot(family):
    for layout in layouts(family):
        for divider in (o for o in layout.obstacles if o.kind == DIVIDERS[family]):
            points = np.concatenate(divider.polygons)
            axis = int(np.argmin(np.ptp(points, axis=0)))  # across the divider
            along = 1 - axis
            walls = [p for p in divider.polygons if np.ptp(p[:, along]) > np.ptp(p[:, axis])]
            spans = sorted((p[:, along].min(), p[:, along].max()) for p in walls)
            gaps = [b[0] - a[1] for a, b in itertools.pairwise(spans)]
            assert len(gaps) == 1  # one opening in the wall across the arena
            corridor = [p for p in divider.polygons if not any(p is w for w in walls)]
            if corridor:  # the opening is a corridor: its walls set the width
                inner = sorted((p[:, along].min(), p[:, along].max()) for p in corridor)
                width = inner[1][0] - inner[0][1]
            else:
                width = gaps[0]
            assert 2 * ROBOT_RADIUS < width <= NARROW_GAP + 1e-6


@pytest.mark.parametrize(
    "hard, easy",
    [
        ("hard", "train"),
        ("hard_unseen", "unseen"),
        ("dense_hard", "train"),
        ("dense_hard_unseen", "unseen"),
        ("wide_dense_hard", "train"),
        ("wide_dense_hard_unseen", "unseen"),
        ("sparse_hard", "train"),
        ("sparse_hard_unseen", "unseen"),
    ],
)
def test_hard_families_are_denser_and_have_dead_ends(hard, easy):
    for h, e in zip(layouts(hard), layouts(easy), strict=True):
        assert sum(o.kind == "trap" for o in h.obstacles) == 3
        scattered = [o for o in h.obstacles if o.kind not in ("trap", DIVIDERS[hard])]
        assert len(scattered) > len(e.obstacles)
        free_h = len(h.free_points(ROBOT_RADIUS, SPAWN_MARGIN))
        assert free_h < 0.7 * len(e.free_points(ROBOT_RADIUS, SPAWN_MARGIN))


def assert_turned_prefix(layout, hard, n: int) -> None:
    """The first ``n`` obstacles of ``layout`` are those of ``hard``, turned about the
    arena centre by a multiple of a quarter-turn (zero turns included)."""
    assert [o.kind for o in layout.obstacles[:n]] == [o.kind for o in hard.obstacles[:n]]
    points = np.concatenate([p for o in layout.obstacles[:n] for p in o.polygons])
    hard_points = np.concatenate([p for o in hard.obstacles[:n] for p in o.polygons])
    turns = [np.linalg.matrix_power(QUARTER, k) for k in range(4)]
    assert any(np.allclose(points, hard_points @ t.T, atol=1e-5) for t in turns)


@pytest.mark.parametrize(
    ("sparse", "hard", "shapes"),
    [
        ("sparse_hard", "hard", SPARSE_HARD_OBSTACLES),
        ("sparse_hard_unseen", "hard_unseen", SPARSE_HARD_UNSEEN_OBSTACLES),
    ],
)
def test_sparse_families_are_hard_layouts_with_fewer_scattered_shapes(sparse, hard, shapes):
    """A sparse layout is the hard layout of its seed cut after its first ``shapes``
    scattered shapes (the training family turned by a quarter-turn of its own), and has
    more free floor."""
    for seed in range(4):
        s, h = (FAMILIES[f](np.random.default_rng([seed, 0]), HALF) for f in (sparse, hard))
        assert len(s.obstacles) == 2 + 3 + shapes < len(h.obstacles)  # dividers, traps
        assert_turned_prefix(s, h, len(s.obstacles))
        free_s = len(s.free_points(ROBOT_RADIUS, SPAWN_MARGIN))
        assert free_s > len(h.free_points(ROBOT_RADIUS, SPAWN_MARGIN))


@pytest.mark.parametrize(
    "dense, hard, filler, clearance",
    [
        ("dense_hard", "hard", "crate", DENSE_FILL_CLEARANCE),
        ("dense_hard_unseen", "hard_unseen", "post", DENSE_FILL_CLEARANCE),
        ("wide_dense_hard", "hard", "crate", WIDE_FILL_CLEARANCE),
        ("wide_dense_hard_unseen", "hard_unseen", "post", WIDE_FILL_CLEARANCE),
    ],
)
def test_dense_families_are_hard_layouts_plus_fillers_the_robot_drives_round(
    dense, hard, filler, clearance
):
    """A dense layout is the hard layout of its seed with only the first scattered shapes
    (the training family turned by a quarter-turn of its own), plus fillers; each filler
    keeps the fill clearance from every other edge, walls included, so it never narrows a
    gap below the robot's width."""
    for seed in range(4):
        d, h = (FAMILIES[f](np.random.default_rng([seed, 0]), HALF) for f in (dense, hard))
        base = 2 + 3 + DENSE_BASE_SHAPES  # dividers, traps, first scattered shapes
        assert_turned_prefix(d, h, base)
        fillers = d.obstacles[base:]
        assert len(fillers) >= 15 and {o.kind for o in fillers} == {filler}
        for i, f in enumerate(fillers):
            others = [o for o in d.all_obstacles if o is not f]
            edges = polygon_edges([p for o in others for p in o.polygons])
            gap = point_clearance(f.polygons[0], edges).min()
            assert gap >= clearance - 1e-6 > 2 * ROBOT_RADIUS, (seed, i, gap)
