"""Batched 2-D LiDAR in torch, on the env's device.

SAPIEN's GPU physics has no ray cast, so ranges are computed from the padded segment
tensor of the layouts (``[N, S, 4]`` rows ``(x0, y0, x1, y1)``, padding rows masked
out by ``valid`` [N, S]). Each call is one broadcast over envs, beams and segments,
with no Python loop.
"""

from __future__ import annotations

import torch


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
    d = torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1)[:, :, None, :]  # N,B,1,2
    p = segments[:, None, :, :2]  # N,1,S,2
    e = segments[:, None, :, 2:] - p
    w = p - origins[:, None, None, :]
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]  # N,B,S
    safe = torch.where(denom.abs() > 1e-9, denom, torch.ones_like(denom))
    t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / safe
    u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / safe
    hit = (denom.abs() > 1e-9) & (t >= 0) & (u >= 0) & (u <= 1) & valid[:, None, :]
    t = torch.where(hit, t, torch.full_like(t, max_range))
    return t.amin(dim=-1).clamp(max=max_range)
