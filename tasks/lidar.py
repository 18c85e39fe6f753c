"""Batched 2-D LiDAR in torch, on the env's device.

SAPIEN's GPU physics has no ray cast, so ranges are computed from the padded segment
tensor of the layouts (``[N, S, 4]`` rows ``(x0, y0, x1, y1)``, padding rows masked
out by ``valid`` [N, S]), batched over envs, beams and segments with no Python loop.
The rows are turned once per layout into :class:`SegmentPlanes`, the contiguous
coordinate planes the kernels read.

Two evaluation orders give bit-identical ranges (the same arithmetic per ray-segment pair):

- dense: every ray against every segment, one ``[N, B, S]`` broadcast. No host sync, so
  it is used on the GPU, and on the CPU for small batches, where op overhead dominates;
- candidates (CPU, large batches): a segment seen from the origin subtends an arc of
  directions, and only the beams inside that arc (widened by ``ANGLE_MARGIN``) can hit
  it; only those pairs are tested (about 60x fewer than dense for the default layouts).
  When the beams are uniformly spaced, ``heading + i 2 pi / B`` as the env casts them,
  the arc's beams follow from its ends by rounding; otherwise beams are sorted by
  direction per env and the arc's beams found by binary search. The env's own CPU path
  (one env per process) stays below the dense threshold; this order serves large CPU
  batches of rays, e.g. many envs' scans evaluated together.

The CPU kernels avoid comparisons, boolean masks and ``where`` on large tensors (several
times slower there than float arithmetic): conditions become ``0.0`` / ``-1.0`` floats.
A NaN origin or angle gives NaN ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

TWO_PI = 2 * math.pi
ANGLE_MARGIN = 1e-3
"""Radians added on both sides of a segment's arc, far above float32 angle rounding."""
ENDPOINT_TOLERANCE = 1e-3
"""Metres; closer to an endpoint, float32 rounding of the arc could exceed the margin."""
UNIFORM_TOLERANCE = 1e-5
"""Radians; beams this close to ``heading + i 2 pi / B`` count as uniformly spaced (the arcs
are widened by as much)."""
DENSE_MAX_PAIRS = 2**16
"""Up to this many ray-segment pairs the dense order is faster on the CPU."""
MIN_DENOMINATOR = torch.nextafter(torch.tensor(1e-9), torch.tensor(1.0)).item()
"""The smallest float32 above 1e-9: rays and segments whose directions have a smaller cross
product are parallel (never hit)."""
MISS = 1e30
"""Added to the distance of a ray-segment pair that does not hit (above any range)."""


@dataclass(frozen=True, eq=False)
class SegmentPlanes:
    """The padded segments of the layouts as contiguous coordinate planes, built once per
    layout by :meth:`from_rows` (strided views of the rows are several times slower to
    compute with): ``ends`` [x | y, start | end, N, S], ``vectors`` [x | y, N, S] (end
    less start, zero on padding rows, which are then parallel to every ray) and ``valid``
    [N, S]."""

    ends: torch.Tensor
    vectors: torch.Tensor
    valid: torch.Tensor

    @classmethod
    def from_rows(cls, segments: torch.Tensor, valid: torch.Tensor) -> SegmentPlanes:
        """Planes of ``segments`` [N, S, 4] rows ``(x0, y0, x1, y1)``, ``valid`` [N, S]."""
        n, s = segments.shape[:2]
        ends = segments.reshape(n, s, 2, 2).permute(3, 2, 0, 1).contiguous()
        return cls(ends, (ends[:, 1] - ends[:, 0]) * valid, valid)

    @property
    def num_segments(self) -> int:
        return self.valid.shape[1]

    def relative_to(self, points: torch.Tensor) -> torch.Tensor:
        """Segment ends less ``points`` [N, 2], as [x | y, start | end, N, S]."""
        return self.ends - points.T[:, None, :, None]


def cast_rays(
    origins: torch.Tensor, angles: torch.Tensor, planes: SegmentPlanes, max_range: float
) -> torch.Tensor:
    """Ranges ``[N, B]`` of rays from ``origins`` [N, 2] at world ``angles`` [N, B]
    against the segments of ``planes``, clipped to ``max_range``."""
    n, b = angles.shape
    if (
        origins.device.type != "cpu"
        or n * b * planes.num_segments <= DENSE_MAX_PAIRS
        or not (torch.isfinite(origins).all() and torch.isfinite(angles).all())  # arcs need it
    ):
        return cast_rays_dense(origins, angles, planes, max_range)
    return _cast_rays_candidates(origins, angles, planes, max_range)


def cast_rays_dense(origins, angles, planes, max_range) -> torch.Tensor:
    """:func:`cast_rays` as one broadcast over envs x beams x segments."""
    w = planes.relative_to(origins)[..., None, :]  # [x | y, start | end, N, 1, S]
    dx, dy = torch.cos(angles)[..., None], torch.sin(angles)[..., None]  # N,B,1
    ex, ey = (v[:, None, :] for v in planes.vectors)
    t = _hit_distance(dx, dy, w[0, 0], w[1, 0], ex, ey, _side(dx, dy, w))
    return t.amin(dim=-1).clamp(max=max_range)


def _cast_rays_candidates(origins, angles, planes, max_range) -> torch.Tensor:
    """:func:`cast_rays` over the (beam, segment) pairs whose arc test passes."""
    n, b = angles.shape
    device = angles.device
    w, e, valid = planes.relative_to(origins), planes.vectors, planes.valid
    # uniform beams take the rounding route while the arcs' widening stays under one beam
    # spacing (B < 6,221), which the slot arithmetic below relies on
    heading = _uniform_heading(angles) if b * (ANGLE_MARGIN + UNIFORM_TOLERANCE) < TWO_PI else None
    # the arc [lo, lo + |span|] (widened by the margin) of directions from the origin to
    # each segment, in beam spacings from the heading for uniform beams (beam i at i),
    # else in radians
    if heading is None:
        scale, period, margin, shift = 1.0, TWO_PI, ANGLE_MARGIN, ANGLE_MARGIN
    else:
        scale, period = b / TWO_PI, b
        margin = (ANGLE_MARGIN + UNIFORM_TOLERANCE) * scale
        shift = heading * scale + margin
    a = torch.atan2(w[1], w[0]).mul_(scale).sub_(shift)  # [start | end, N, S], less the margin
    span = a[1] - a[0]
    span.sub_(torch.round(span / period).mul_(period))  # wrapped to +-period / 2
    lo = span.clamp(max=0).add_(a[0])
    span.abs_()
    # all directions where the origin is (nearly) on the segment or at an endpoint, where
    # the arc is ill-conditioned: 0 there, -1 elsewhere
    d2 = w[0].square().addcmul_(w[1], w[1])
    near = torch.minimum(d2[0], d2[1]).neg_().add_(ENDPOINT_TOLERANCE**2)
    all_round = _negative(torch.maximum(near, span - (period / 2 - margin)))
    if heading is None:
        sorted_angles, order = torch.sort(torch.remainder(angles, TWO_PI), dim=1)
        circle = torch.cat([sorted_angles, sorted_angles + TWO_PI], dim=1)
        lo = torch.remainder(lo, TWO_PI)
        first = torch.searchsorted(circle, lo)
        hi = lo.add_(span).add_(2 * margin)
        count = torch.searchsorted(circle, hi, right=True).sub_(first).float()
    else:
        # lo >= -2 B - margin > -2 B - 1 since a >= -1.5 B - margin, so slots from 2 B on
        # (below) hold beams 0, 1, ...
        first = lo.ceil()
        count = lo.add_(span).add_(2 * margin + 1).floor_().sub_(first)
        first = first.int().add_(2 * b)
    count = count.add_(all_round.add_(1), alpha=b).clamp_(0, b).mul_(valid.to(count.dtype))
    count = count.int().reshape(-1)
    # one row per candidate pair: its segment (flat env * S + s) and its slot; each env has
    # 4 B beam slots (env * 4 B + j), slot j for beam j mod B (the j mod B-th in direction
    # order if sorted); index_select: the fastest 1-D gather on the CPU
    end = count.cumsum(0, dtype=torch.int32)
    pair = _repeat_index(count, end)
    env_slots = torch.arange(0, n * 4 * b, 4 * b, device=device, dtype=torch.int32)[:, None]
    base = (first + env_slots).reshape(-1).sub_(end).add_(count)
    slot = base.index_select(0, pair).add_(torch.arange(len(pair), device=device, dtype=pair.dtype))
    dx, dy = torch.cos(angles), torch.sin(angles)
    if heading is None:
        dx, dy = dx.gather(1, order), dy.gather(1, order)
    dx, dy = (v.repeat(1, 4).reshape(-1).index_select(0, slot) for v in (dx, dy))
    w = w.reshape(4, -1).index_select(1, pair).reshape(2, 2, -1)  # dim 1: a fast gather here
    ex, ey = (v.reshape(-1).index_select(0, pair) for v in e)
    t = _hit_distance(dx, dy, w[0, 0], w[1, 0], ex, ey, _side(dx, dy, w))
    ranges = torch.full((n * 4 * b,), max_range, device=device, dtype=t.dtype)
    ranges = ranges.scatter_reduce_(0, slot, t, "amin").reshape(n, 4, b).amin(dim=1)
    return ranges if heading is not None else torch.empty_like(ranges).scatter_(1, order, ranges)


def _uniform_heading(angles) -> torch.Tensor | None:
    """Headings [N, 1] in [0, 2 pi] if every row of ``angles`` is ``heading + i 2 pi / B``
    within ``UNIFORM_TOLERANCE``, else None."""
    b = angles.shape[1]
    heading = torch.remainder(angles[:, :1], TWO_PI)
    offset = angles - heading - torch.arange(b, device=angles.device) * (TWO_PI / b)
    residual = torch.remainder(offset + math.pi, TWO_PI) - math.pi
    return heading if residual.abs().max() <= UNIFORM_TOLERANCE else None


def _repeat_index(count, end) -> torch.Tensor:
    """``torch.repeat_interleave(count)`` (index i ``count[i]`` times) given ``end =
    count.cumsum(0)``, about 3x faster on the CPU: output position p holds the last index
    whose run starts at or before p, so the running count of run starts, less one."""
    starts = torch.zeros(int(end[-1]) + 1, dtype=end.dtype, device=end.device)
    starts.index_add_(0, end - count, count.new_ones(1).expand_as(count))
    return starts[:-1].cumsum(0, dtype=end.dtype).sub_(1)


def _side(dx, dy, w) -> torch.Tensor:
    """Product of the cross products ``d x w`` of the ray directions with the segments'
    start and end (``w`` [x | y, start | end, ...] relative to the origin): positive where
    both ends lie on one side of the ray's line. A vertex shared by two segments gets the
    same cross product in both, so a ray through it cannot miss both."""
    cross = (dx * w[1]).sub_(dy * w[0])
    return cross[0].mul_(cross[1])


def _hit_distance(dx, dy, wx, wy, ex, ey, side) -> torch.Tensor:
    """Distance along unit ray directions ``d`` to segments ``p + u e`` (``w = p - origin``),
    ``MISS`` or twice that added where the ray misses (behind the origin, ``side`` > 0 from
    :func:`_side`, or parallel); all arguments broadcast together."""
    denom = (dx * ey).sub_(dy * ex)
    parallel = _negative(denom.abs().sub_(MIN_DENOMINATOR))
    safe = denom.sub_(parallel)  # any nonzero divisor for parallel pairs
    t = (wx * ey).sub_(wy * ex) / safe
    outside = _negative(torch.minimum(t, side.neg_()))  # t < 0 or both ends on one side
    return t.sub_(outside.add_(parallel), alpha=MISS)


def _negative(x: torch.Tensor) -> torch.Tensor:
    """``-1.0`` where ``x < 0``, else ``0.0`` (in place)."""
    return x.clamp_(-1, 0).floor_()
