"""Seeded obstacle layouts: the training family (``MCBNav-v0``) and the unseen family.

Every layout has at least one narrow passage slightly wider than the robot, which is
where most early collisions happen. The training family splits the arena with a
divider wall that has one narrow and one wide opening and adds cylinders, boxes,
convex blobs and L-shapes. The unseen family uses other shapes (U-shapes, triangles,
concave blobs, thin walls, small posts), is denser, and its narrow passage is a short
corridor between two parallel walls.

The hard families (``MCBNavHard-v0``) add a second divider, U-shaped dead ends and more
clutter; their dense versions (``MCBNavHard-v1``, and ``MCBNavHard-v2`` with wider gaps)
fill the open floor of a hard layout with small shapes the robot can drive round; their
sparse versions (``MCBNavHard-v4``) draw fewer scattered shapes.

Each family is drawn for bases up to a design radius (:data:`DESIGN_RADII`): rect_base's
for the training and unseen families, TurtleBot2's for the hard ones; :func:`make_layout`
zooms a family for larger bases (:func:`layout_scale`).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from .geometry import (
    Layout,
    Obstacle,
    box_polygon,
    convex_hull_2d,
    point_clearance,
    points_in_convex,
    polygon_edges,
    regular_polygon,
    transform_polygon,
)

NARROW_GAP = 0.5
"""Width of the narrow passage in metres (the TurtleBot2 disk is 0.36 m wide)."""
TRAIN_OBSTACLES = 18
UNSEEN_OBSTACLES = 24
"""Scattered obstacles per layout besides the narrow passage; bounding circles keep at
least 0.4 m apart, so most gaps between obstacles are only slightly wider than the robot."""


def _random_blob(rng: np.random.Generator, radius: float) -> np.ndarray:
    angles = np.sort(rng.uniform(0, 2 * np.pi, 8))
    radii = radius * rng.uniform(0.6, 1.0, 8)
    return convex_hull_2d(np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1))


def cylinder(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    r = rng.uniform(0.15, 0.35)
    return [regular_polygon(0.0, 0.0, r)], r


def box(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    hx, hy = rng.uniform(0.1, 0.4, 2)
    return [box_polygon(0.0, 0.0, hx, hy)], float(np.hypot(hx, hy))


def convex_blob(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    r = rng.uniform(0.25, 0.4)
    return [_random_blob(rng, r)], r


def l_shape(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    a, b, t = rng.uniform(0.3, 0.5), rng.uniform(0.3, 0.5), 0.06
    pieces = [box_polygon(a / 2 - t, 0.0, a / 2 + t, t), box_polygon(-t, b / 2, t, b / 2 + t)]
    return pieces, float(np.hypot(a, b))


def u_shape(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    w, d, t = rng.uniform(0.3, 0.5), rng.uniform(0.25, 0.45), 0.05
    pieces = [
        box_polygon(0.0, 0.0, w + t, t),
        box_polygon(-w, d / 2, t, d / 2),
        box_polygon(w, d / 2, t, d / 2),
    ]
    return pieces, float(np.hypot(w + t, d))


def triangle(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    r = rng.uniform(0.2, 0.4)
    angles = np.array([0.0, 2.0, 4.0]) + rng.uniform(-0.3, 0.3, 3)
    return [np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)], r


def concave_blob(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    pieces = [_random_blob(rng, 0.2) + offset for offset in rng.uniform(-0.18, 0.18, (3, 2))]
    return pieces, 0.45


def thin_wall(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    half = rng.uniform(0.3, 0.6)
    return [box_polygon(0.0, 0.0, half, 0.03)], half


def post(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    r = rng.uniform(0.08, 0.15)
    return [regular_polygon(0.0, 0.0, r, sides=12)], r


ShapeFn = Callable[[np.random.Generator], tuple[list[np.ndarray], float]]
TRAIN_SHAPES: list[ShapeFn] = [cylinder, box, convex_blob, l_shape]
UNSEEN_SHAPES: list[ShapeFn] = [u_shape, triangle, concave_blob, thin_wall, post]


def _scatter(
    rng: np.random.Generator,
    layout: Layout,
    shapes: list[ShapeFn],
    count: int,
    keep_out: list[tuple[float, float, float]],
    spacing: float,
    keep_out_spacing: float | None = None,
) -> list[tuple[float, float, float]]:
    """Place ``count`` random shapes, keeping bounding circles ``spacing`` apart from each
    other and ``keep_out_spacing`` (default ``spacing``) from the ``keep_out`` circles;
    returns ``keep_out`` plus the placed shapes' bounding circles."""
    circles = np.zeros((len(keep_out) + count, 4))  # x, y, radius, margin to a new shape
    circles[: len(keep_out), :3] = np.reshape(keep_out, (-1, 3))
    circles[: len(keep_out), 3] = spacing if keep_out_spacing is None else keep_out_spacing
    circles[len(keep_out) :, 3] = spacing
    n = len(keep_out)
    for _ in range(200 * count):
        if n - len(keep_out) == count:
            break
        shape = shapes[rng.integers(len(shapes))]
        local, radius = shape(rng)
        lim = layout.half_size - radius - 0.1
        cx, cy = rng.uniform(-lim, lim, 2)
        x, y, r, margin = circles[:n].T
        if (np.hypot(cx - x, cy - y) < radius + r + margin).any():
            continue
        yaw = rng.uniform(-np.pi, np.pi)
        polys = [transform_polygon(p, cx, cy, yaw) for p in local]
        layout.obstacles.append(Obstacle(polys, kind=shape.__name__))
        circles[n, :3] = cx, cy, radius
        n += 1
    return [tuple(c) for c in circles[:n, :3].tolist()]


def _rotate_layout(layout: Layout, quarter_turns: int) -> None:
    """Rotate all obstacles by a multiple of 90 degrees about the arena centre."""
    for o in layout.obstacles:
        o.polygons = [transform_polygon(p, 0.0, 0.0, quarter_turns * np.pi / 2) for p in o.polygons]


def training_layout(rng: np.random.Generator, half_size: float = 2.5) -> Layout:
    """Divider wall with a narrow and a wide opening, plus scattered obstacles."""
    layout = Layout(half_size)
    x = rng.uniform(-0.6, 0.6)
    wide = rng.uniform(0.9, 1.2)
    lo, hi = -half_size, half_size
    narrow_c = rng.uniform(lo + 0.5, 0.0 - NARROW_GAP)
    wide_c = rng.uniform(0.3 + wide / 2, hi - 0.5 - wide / 2)
    cuts = [
        lo,
        narrow_c - NARROW_GAP / 2,
        narrow_c + NARROW_GAP / 2,
        wide_c - wide / 2,
        wide_c + wide / 2,
        hi,
    ]
    pieces = [
        box_polygon(x, (a + b) / 2, 0.05, (b - a) / 2)
        for a, b in zip(cuts[::2], cuts[1::2], strict=True)
        if b - a > 1e-3
    ]
    layout.obstacles.append(Obstacle(pieces, kind="divider"))
    keep_out = [(x, y, 0.05) for y in np.linspace(lo, hi, 21)]
    keep_out += [(x, narrow_c, 0.6), (x, wide_c, 0.5)]
    _scatter(rng, layout, TRAIN_SHAPES, TRAIN_OBSTACLES, keep_out, spacing=0.42)
    _rotate_layout(layout, int(rng.integers(4)))
    return layout


def unseen_layout(rng: np.random.Generator, half_size: float = 2.5) -> Layout:
    """A short narrow corridor between two walls, plus denser scattered other shapes."""
    layout = Layout(half_size)
    cx, cy = rng.uniform(-1.0, 1.0, 2)
    length, yaw = rng.uniform(0.8, 1.2), rng.uniform(-np.pi, np.pi)
    offset = NARROW_GAP / 2 + 0.04
    walls = [box_polygon(0.0, side * offset, length / 2, 0.04) for side in (-1, 1)]
    layout.obstacles.append(
        Obstacle([transform_polygon(w, cx, cy, yaw) for w in walls], kind="corridor")
    )
    keep_out = [(cx, cy, length / 2 + 0.2)]
    _scatter(rng, layout, UNSEEN_SHAPES, UNSEEN_OBSTACLES, keep_out, spacing=0.4)
    return layout


HARD_OBSTACLES = 40
HARD_UNSEEN_OBSTACLES = 44
HARD_TRAPS = 3
HARD_WALL_SPACING = 0.05
"""The hard families: scattered obstacles besides the dividers (or corridors), and U-shaped
dead ends whose mouth is wide enough to drive in and turn on the spot."""
SPARSE_HARD_OBSTACLES = 25
SPARSE_HARD_UNSEEN_OBSTACLES = 28
"""The sparse hard families (``MCBNavHard-v4``): at most this many scattered shapes in
place of ``HARD_OBSTACLES`` and ``HARD_UNSEEN_OBSTACLES`` (about 5/8 as many), the first
ones the hard layout of the same seed places."""


def trap(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    """A U-shaped dead end, open towards +y: 0.7-0.8 m wide inside, 0.5-0.7 m deep."""
    half, depth, t = rng.uniform(0.35, 0.4), rng.uniform(0.5, 0.7), 0.05
    pieces = [
        box_polygon(0.0, -depth / 2 - t, half + 2 * t, t),
        box_polygon(-half - t, 0.0, t, depth / 2),
        box_polygon(half + t, 0.0, t, depth / 2),
    ]
    return pieces, float(np.hypot(half + 2 * t, depth / 2 + 2 * t))


def _walls_with_gaps(x: float, gaps: list[tuple[float, float]], half_size: float) -> Obstacle:
    """A thin wall along ``x = const`` across the arena, open at ``(centre, width)`` gaps."""
    cuts = [-half_size]
    for centre, width in sorted(gaps):
        cuts += [centre - width / 2, centre + width / 2]
    cuts.append(half_size)
    pieces = [
        box_polygon(x, (a + b) / 2, 0.05, (b - a) / 2)
        for a, b in zip(cuts[::2], cuts[1::2], strict=True)
        if b - a > 1e-3
    ]
    return Obstacle(pieces, kind="divider")


def _divider_keep_out(x: float, half_size: float) -> list[tuple[float, float, float]]:
    """Keep-out circles along a divider at ``x``, dense enough that shapes kept
    ``HARD_WALL_SPACING`` from them never touch it."""
    return [(x, y, 0.1) for y in np.linspace(-half_size, half_size, 71)]


def _passage_keep_out(x: float, passage: float) -> list[tuple[float, float, float]]:
    """Keep-out circles around a divider's passage at ``y = passage`` and both of its
    mouths, so that clutter never closes the passage."""
    return [(x, passage, 0.9), (x - 0.8, passage, 0.6), (x + 0.8, passage, 0.6)]


def _traps_and_clutter(
    rng: np.random.Generator,
    layout: Layout,
    keep_out: list[tuple[float, float, float]],
    shapes: list[ShapeFn],
    count: int,
    spacing: float,
) -> None:
    """``HARD_TRAPS`` U-shaped traps, then ``count`` of ``shapes`` kept ``spacing`` apart,
    all kept ``HARD_WALL_SPACING`` from the dividers' ``keep_out`` circles."""
    keep_out = _scatter(rng, layout, [trap], HARD_TRAPS, keep_out, 0.3, HARD_WALL_SPACING)
    _scatter(rng, layout, shapes, count, keep_out, spacing, HARD_WALL_SPACING)


def _hard_base(
    rng: np.random.Generator, half_size: float, shapes: int = HARD_OBSTACLES
) -> tuple[Layout, list[tuple[float, float, float]]]:
    """The training family of the hard pair before its quarter-turn: two dividers, each
    open only at one narrow passage, U-shaped traps and denser training shapes; returns
    the layout and the keep-out circles of its passages."""
    layout = Layout(half_size)
    keep_out, passages = [], []
    for side in (-1, 1):
        x = side * half_size / 3 + rng.uniform(-0.3, 0.3)
        centre = rng.uniform(-half_size + 0.6, half_size - 0.6)
        layout.obstacles.append(_walls_with_gaps(x, [(centre, NARROW_GAP)], half_size))
        keep_out += _divider_keep_out(x, half_size)
        passages += _passage_keep_out(x, centre)
    _traps_and_clutter(rng, layout, keep_out + passages, TRAIN_SHAPES, shapes, 0.3)
    return layout, passages


def _hard_unseen_base(
    rng: np.random.Generator, half_size: float, shapes: int = HARD_UNSEEN_OBSTACLES
) -> tuple[Layout, list[tuple[float, float, float]]]:
    """The unseen family of the hard pair: two dividers, each passable only through one
    short narrow corridor, U-shaped traps and denser unseen shapes; returns the layout
    and the keep-out circles of its passages."""
    layout = Layout(half_size)
    keep_out, passages = [], []
    offset = NARROW_GAP / 2 + 0.04
    for side in (-1, 1):
        x = side * half_size / 3 + rng.uniform(-0.3, 0.3)
        centre, length = rng.uniform(-half_size + 0.8, half_size - 0.8), rng.uniform(0.8, 1.2)
        divider = _walls_with_gaps(x, [(centre, 2 * offset + 0.08)], half_size)
        divider.polygons += [box_polygon(x, centre + s * offset, length / 2, 0.04) for s in (-1, 1)]
        divider.kind = "corridor_divider"
        layout.obstacles.append(divider)
        keep_out += _divider_keep_out(x, half_size)
        passages += _passage_keep_out(x, centre)
    _traps_and_clutter(rng, layout, keep_out + passages, UNSEEN_SHAPES, shapes, 0.28)
    return layout, passages


def hard_layout(
    rng: np.random.Generator, half_size: float = 2.5, shapes: int = HARD_OBSTACLES
) -> Layout:
    """Two dividers, each open only at one narrow passage, U-shaped traps and up to
    ``shapes`` scattered training shapes: most start/goal pairs are joined only through
    narrow passages."""
    layout, _ = _hard_base(rng, half_size, shapes)
    _rotate_layout(layout, int(rng.integers(4)))
    return layout


def hard_unseen_layout(
    rng: np.random.Generator, half_size: float = 2.5, shapes: int = HARD_UNSEEN_OBSTACLES
) -> Layout:
    """Two dividers, each passable only through one short narrow corridor, U-shaped traps
    and up to ``shapes`` scattered unseen shapes."""
    layout, _ = _hard_unseen_base(rng, half_size, shapes)
    return layout


DENSE_BASE_SHAPES = 10
DENSE_FILL = 40
DENSE_FILL_CLEARANCE = 0.38
DENSE_FILL_POOL = 8192
WIDE_FILL_CLEARANCE = 0.42
"""The dense hard families (``MCBNavHard-v1``): the hard layout with only its first
``DENSE_BASE_SHAPES`` scattered shapes, then up to ``DENSE_FILL`` small fillers on its open
floor, each at least ``DENSE_FILL_CLEARANCE`` from every edge of the layout (more than the
robot is wide, so the robot can drive round every filler) and clear of the dividers'
passages and their mouths. Fillers stop when none of ``DENSE_FILL_POOL`` random places
fits one (the floor is full) or ``DENSE_FILL`` are placed. ``MCBNavHard-v2`` fills the
same way with ``WIDE_FILL_CLEARANCE``, so fewer fillers fit and the gaps round them are
wider."""


def crate(rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    """A small box, 8-16 cm a side: the dense training family's filler."""
    hx, hy = rng.uniform(0.04, 0.08, 2)
    return [box_polygon(0.0, 0.0, hx, hy)], float(np.hypot(hx, hy))


def _fill(
    rng: np.random.Generator,
    layout: Layout,
    shape: ShapeFn,
    passages: list[tuple[float, float, float]],
    gap: float,
) -> None:
    """Add up to ``DENSE_FILL`` shapes where their bounding circle keeps ``gap`` metres
    from every edge of ``layout`` (measured exactly, unlike
    :func:`_scatter`'s bounding circles, so fillers reach into the gaps between shapes),
    outside every obstacle and clear of the ``passages`` circles.

    Places are drawn once, ``DENSE_FILL_POOL`` uniform points, with their clearance; each
    filler takes the first place that fits it and lowers the clearance of the others."""
    half = layout.half_size
    centres = rng.uniform(-half, half, (DENSE_FILL_POOL, 2))
    px, py, pr = np.reshape(passages, (-1, 3)).T
    passage_gap = (np.hypot(centres[:, :1] - px, centres[:, 1:] - py) - pr).min(axis=1)
    clearance = point_clearance(centres, layout.segments())
    for poly in layout.polygons():
        clearance[points_in_convex(centres, poly)] = -np.inf
    for _ in range(DENSE_FILL):
        local, radius = shape(rng)
        fits = (clearance >= radius + gap) & (passage_gap >= radius)
        if not fits.any():
            return
        i = int(np.argmax(fits))
        polys = [transform_polygon(p, *centres[i], rng.uniform(-np.pi, np.pi)) for p in local]
        layout.obstacles.append(Obstacle(polys, kind=shape.__name__))
        clearance = np.minimum(clearance, point_clearance(centres, polygon_edges(polys)))


def dense_hard_layout(
    rng: np.random.Generator, half_size: float = 2.5, gap: float = DENSE_FILL_CLEARANCE
) -> Layout:
    """A hard training layout with only its first ``DENSE_BASE_SHAPES`` scattered shapes
    (drawn as :func:`hard_layout` draws them) and small crates on its open floor, each
    ``gap`` metres from every other edge, turned by a quarter-turn of its own."""
    layout, passages = _hard_base(rng, half_size, DENSE_BASE_SHAPES)
    quarter_turns = int(rng.integers(4))
    _fill(rng, layout, crate, passages, gap)
    _rotate_layout(layout, quarter_turns)
    return layout


def dense_hard_unseen_layout(
    rng: np.random.Generator, half_size: float = 2.5, gap: float = DENSE_FILL_CLEARANCE
) -> Layout:
    """A hard unseen layout with only its first ``DENSE_BASE_SHAPES`` scattered shapes
    (drawn as :func:`hard_unseen_layout` draws them) and small posts on its open floor,
    each ``gap`` metres from every other edge."""
    layout, passages = _hard_unseen_base(rng, half_size, DENSE_BASE_SHAPES)
    _fill(rng, layout, post, passages, gap)
    return layout


FAMILIES: dict[str, Callable[[np.random.Generator, float], Layout]] = {
    "train": training_layout,
    "unseen": unseen_layout,
    "hard": hard_layout,
    "hard_unseen": hard_unseen_layout,
    "dense_hard": dense_hard_layout,
    "dense_hard_unseen": dense_hard_unseen_layout,
    "wide_dense_hard": partial(dense_hard_layout, gap=WIDE_FILL_CLEARANCE),
    "wide_dense_hard_unseen": partial(dense_hard_unseen_layout, gap=WIDE_FILL_CLEARANCE),
    "sparse_hard": partial(hard_layout, shapes=SPARSE_HARD_OBSTACLES),
    "sparse_hard_unseen": partial(hard_unseen_layout, shapes=SPARSE_HARD_UNSEEN_OBSTACLES),
}

DESIGN_RADII: dict[str, float] = {
    "train": 0.25,
    "unseen": 0.25,
    "hard": 0.18,
    "hard_unseen": 0.18,
    "dense_hard": 0.18,
    "dense_hard_unseen": 0.18,
    "wide_dense_hard": 0.18,
    "wide_dense_hard_unseen": 0.18,
    "sparse_hard": 0.18,
    "sparse_hard_unseen": 0.18,
}
"""Per family, the bounding radius in metres of the largest base it is drawn for. The
training and unseen families: rect_base's 0.40 m x 0.30 m box (0.25 m). The hard families:
the TurtleBot2 disk (0.18 m), since their dividers open only at 0.5 m passages, which a
bounding disk of 0.25 m plus the 1 cm of spawn-region connectivity does not pass (its
spawns would fall in one strip)."""


def layout_scale(bounding_radius: float, family: str) -> float:
    """The zoom of ``family``'s layouts for a base of ``bounding_radius``.

    Exactly 1 up to the family's :data:`DESIGN_RADII` entry, so turtlebot2 gets every
    family's layouts bit for bit and rect_base those of the training and unseen families;
    above it ``bounding_radius / DESIGN_RADII[family]``, so a larger base stands to its
    arena, obstacles, gaps and passages as the design base does to the unscaled ones, and
    each narrow passage stays wider than the base (training and unseen: Scout Mini 1.69,
    Go2 1.53; hard: rect_base 1.39, Scout Mini 2.34, Go2 2.13). Paths grow by the same
    factor, against a horizon that does not.
    """
    if family not in DESIGN_RADII:
        raise ValueError(f"unknown layout family {family!r}; use one of {list(DESIGN_RADII)}")
    return max(1.0, bounding_radius / DESIGN_RADII[family])


def make_layout(
    family: str, rng: np.random.Generator, half_size: float, scale: float = 1.0
) -> Layout:
    """A layout of ``family`` (a key of :data:`FAMILIES`) zoomed by ``scale``
    (:func:`zoom_layout`)."""
    return zoom_layout(FAMILIES[family](rng, half_size), scale)


def zoom_layout(layout: Layout, scale: float) -> Layout:
    """``layout`` zoomed by ``scale`` about the arena centre: arena, obstacles, gaps and
    passages (heights stay); ``layout`` itself when ``scale`` is 1."""
    if scale == 1.0:
        return layout
    obstacles = [
        Obstacle([p * scale for p in o.polygons], o.height, o.kind) for o in layout.obstacles
    ]
    return Layout(layout.half_size * scale, obstacles, layout.wall_thickness, layout.wall_height)
