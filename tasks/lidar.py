"""Batched 2-D LiDAR in torch, on the env's device.

SAPIEN's GPU physics has no ray cast, so ranges are computed from the padded segment
tensor of the layouts (``[N, S, 4]`` rows ``(x0, y0, x1, y1)``, padding rows masked
out by ``valid`` [N, S]), batched over envs, beams and segments with no Python loop.

Two evaluation orders give bit-identical ranges (the same arithmetic per ray-segment pair):

- dense: every ray against every segment, one ``[N, B, S]`` broadcast. No host sync, so
  it is used on the GPU, and on the CPU for small batches, where op overhead dominates;
- candidates (CPU, large batches): a segment seen from the origin subtends an arc of
  directions, and only the beams inside that arc (widened by ``ANGLE_MARGIN``) can hit
  it; beams are sorted by direction per env, the arc's beams found by binary search, and
  only those pairs are tested (about 40x fewer than dense for the default layouts).
"""

from __future__ import annotations

import math

import torch

TWO_PI = 2 * math.pi
ANGLE_MARGIN = 1e-3
"""Radians added on both sides of a segment's arc, far above float32 angle rounding."""
ENDPOINT_TOLERANCE = 1e-3
"""Metres; closer to an endpoint, float32 rounding of the arc could exceed the margin."""
DENSE_MAX_PAIRS = 2**16
"""Up to this many ray-segment pairs the dense order is faster on the CPU."""


def cast_rays(
    origins: torch.Tensor,
    angles: torch.Tensor,
    segments: torch.Tensor,
    valid: torch.Tensor,
    max_range: float,
) -> torch.Tensor:
    """Ranges ``[N, B]`` of rays from ``origins`` [N, 2] at world ``angles`` [N, B]
    against ``segments`` [N, S, 4] (``valid`` [N, S] marks real rows), clipped to
    ``max_range``."""
    n, b = angles.shape
    if origins.device.type != "cpu" or n * b * segments.shape[1] <= DENSE_MAX_PAIRS:
        return cast_rays_dense(origins, angles, segments, valid, max_range)
    return _cast_rays_candidates(origins, angles, segments, valid, max_range)


def cast_rays_dense(origins, angles, segments, valid, max_range) -> torch.Tensor:
    """:func:`cast_rays` as one broadcast over envs x beams x segments."""
    d = torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1)[:, :, None, :]  # N,B,1,2
    p = segments[:, None, :, :2]  # N,1,S,2
    t = _hit_distance(d, p, segments[:, None, :, 2:] - p, p - origins[:, None, None, :], max_range)
    t = torch.where(valid[:, None, :], t, max_range)
    return t.amin(dim=-1).clamp(max=max_range)


def _cast_rays_candidates(origins, angles, segments, valid, max_range) -> torch.Tensor:
    """:func:`cast_rays` over the (beam, segment) pairs whose arc test passes."""
    n, b = angles.shape
    s = segments.shape[1]
    device = angles.device
    # the arc [start, start + width] of directions from the origin to each segment
    w = segments[..., :2] - origins[:, None, :]
    q = segments[..., 2:] - origins[:, None, :]
    a_w, a_q = torch.atan2(w[..., 1], w[..., 0]), torch.atan2(q[..., 1], q[..., 0])
    span = torch.remainder(a_q - a_w + math.pi, TWO_PI) - math.pi
    start = torch.remainder(torch.where(span >= 0, a_w, a_q) - ANGLE_MARGIN, TWO_PI)
    # all directions when the origin is (nearly) on the segment or at an endpoint, where
    # the arc is ill-conditioned
    endpoint = (
        torch.minimum(w[..., 0].hypot(w[..., 1]), q[..., 0].hypot(q[..., 1])) < ENDPOINT_TOLERANCE
    )
    all_round = (span.abs() >= math.pi - ANGLE_MARGIN) | endpoint
    width = torch.where(all_round, TWO_PI, span.abs() + 2 * ANGLE_MARGIN)
    # beams sorted by direction, the list repeated once shifted by 2 pi for arcs that wrap
    sorted_angles, order = torch.sort(torch.remainder(angles, TWO_PI), dim=1)
    circle = torch.cat([sorted_angles, sorted_angles + TWO_PI], dim=1)
    first = torch.searchsorted(circle, start)
    count = (torch.searchsorted(circle, start + width, right=True) - first).clamp(max=b)
    count = torch.where(valid, count, 0).reshape(-1)
    # one row per candidate pair: its segment (flat env * S + s) and its ray (env * B + beam)
    # (index_select: the fastest 1-D gather on the CPU)
    pair = torch.repeat_interleave(torch.arange(n * s, device=device), count)
    rank = torch.arange(len(pair), device=device) - (count.cumsum(0) - count).index_select(0, pair)
    env = pair // s
    sorted_beam = (first.reshape(-1).index_select(0, pair) + rank) % b
    ray = env * b + order.reshape(-1).index_select(0, env * b + sorted_beam)
    d = torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1).reshape(-1, 2)
    seg = segments.reshape(-1, 4).index_select(0, pair)
    p = seg[:, :2]
    w = p - origins.index_select(0, env)
    t = _hit_distance(d.index_select(0, ray), p, seg[:, 2:] - p, w, max_range)
    ranges = torch.full((n * b,), max_range, device=device, dtype=t.dtype)
    return ranges.scatter_reduce_(0, ray, t, "amin").reshape(n, b)


def _hit_distance(d, p, e, w, max_range) -> torch.Tensor:
    """Distance along unit ray directions ``d`` to segments ``p + u e`` (``w = p - origin``),
    ``max_range`` where the ray misses; all arguments broadcast together."""
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    nonparallel = denom.abs() > 1e-9
    safe = torch.where(nonparallel, denom, 1.0)
    t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / safe
    u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / safe
    return torch.where(nonparallel & (t >= 0) & (u >= 0) & (u <= 1), t, max_range)
