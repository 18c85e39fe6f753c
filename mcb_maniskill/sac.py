"""Soft Actor-Critic with twin Q critics, target critics and automatic entropy tuning.

Observations are ``[l_1..l_m, d_goal, phi_goal..., v, w]``: the first ``lidar_dim`` entries
are LiDAR ranges in metres in ``[0, max_range]``. Every network maps them through its own
trainable reciprocal transform (:class:`ReciprocalLidar`) and passes the rest unchanged.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from mcb_maniskill.replay import Batch

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


@dataclass
class SACConfig:
    """SAC hyper-parameters; the network size is the paper's (4 hidden layers of 100)."""

    hidden_dim: int = 100
    num_layers: int = 4
    actor_lr: float = 3e-4
    critic_lr: float = 3e-4
    alpha_lr: float = 3e-4
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    init_alpha: float = 0.2
    target_entropy: float | None = None  # None -> -act_dim
    init_beta: float = -0.5  # initial reciprocal offset, must be < -BETA_EPS


class ReciprocalLidar(nn.Module):
    """Adaptively parametric reciprocal LiDAR transform ``l -> 1 / (l - beta)`` (IPAPRec).

    ``beta = -(softplus(raw) + BETA_EPS)`` is strictly negative for every value of the
    trainable ``raw``, so the output stays finite and in ``(0, 1 / BETA_EPS]`` for all ranges
    in ``[0, max_range]`` (inputs are clamped to that interval). ``members`` > 1 keeps one
    beta per member of a stacked ensemble whose inputs are ``[members, B, obs_dim]``.
    """

    BETA_EPS = 1e-3

    def __init__(self, lidar_dim: int, max_range: float, init_beta: float, members: int = 1):
        super().__init__()
        if init_beta >= -self.BETA_EPS:
            raise ValueError(f"init_beta must be < {-self.BETA_EPS}, got {init_beta}")
        self.lidar_dim = lidar_dim
        self.max_range = max_range
        raw = math.log(math.expm1(-init_beta - self.BETA_EPS))  # inverse softplus
        self.raw = nn.Parameter(torch.full((members,), raw))

    @property
    def beta(self) -> Tensor:
        return -(F.softplus(self.raw) + self.BETA_EPS)

    def forward(self, obs: Tensor) -> Tensor:
        beta = self.beta.view(-1, *([1] * (obs.dim() - 1)))
        lidar = obs[..., : self.lidar_dim].clamp(0.0, self.max_range)
        return torch.cat([1.0 / (lidar - beta), obs[..., self.lidar_dim :]], dim=-1)


class EnsembleLinear(nn.Module):
    """``members`` independent linear layers applied to inputs of shape [members, B, in]."""

    def __init__(self, members: int, in_features: int, out_features: int):
        super().__init__()
        bound = 1.0 / math.sqrt(in_features)  # the fan-in bound of nn.Linear's default init
        self.weight = nn.Parameter(torch.empty(members, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(members, 1, out_features))
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: Tensor) -> Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


def mlp(
    in_dim: int,
    out_dim: int,
    cfg: SACConfig,
    linear: Callable[[int, int], nn.Module] = nn.Linear,
) -> nn.Sequential:
    """``cfg.num_layers`` hidden layers of ``cfg.hidden_dim`` ReLU units, linear output."""
    dims = [in_dim] + [cfg.hidden_dim] * cfg.num_layers
    layers: list[nn.Module] = []
    for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
        layers += [linear(d_in, d_out), nn.ReLU()]
    layers.append(linear(dims[-1], out_dim))
    return nn.Sequential(*layers)


class TwinQ(nn.Module):
    """Two Q networks stacked into one batched module; ``forward`` returns Q values [2, B]."""

    def __init__(
        self, obs_dim: int, act_dim: int, lidar_dim: int, max_range: float, cfg: SACConfig
    ):
        super().__init__()
        self.lidar = ReciprocalLidar(lidar_dim, max_range, cfg.init_beta, members=2)
        self.net = mlp(obs_dim + act_dim, 1, cfg, functools.partial(EnsembleLinear, 2))

    def forward(self, obs: Tensor, action: Tensor) -> Tensor:
        x = torch.cat([obs, action], dim=-1).expand(2, *obs.shape[:-1], -1)
        return self.net(self.lidar(x)).squeeze(-1)


class Actor(nn.Module):
    """Tanh-squashed diagonal Gaussian policy."""

    def __init__(
        self, obs_dim: int, act_dim: int, lidar_dim: int, max_range: float, cfg: SACConfig
    ):
        super().__init__()
        self.lidar = ReciprocalLidar(lidar_dim, max_range, cfg.init_beta)
        self.net = mlp(obs_dim, 2 * act_dim, cfg)

    def forward(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """Mean and log-std of the pre-squash Gaussian."""
        mean, log_std = self.net(self.lidar(obs)).chunk(2, dim=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(log_std) + 1)
        return mean, log_std

    def sample(self, obs: Tensor, generator: torch.Generator) -> tuple[Tensor, Tensor]:
        """Reparameterised action in (-1, 1) and its log-probability [B]."""
        mean, log_std = self(obs)
        noise = torch.randn(mean.shape, generator=generator, device=mean.device)
        u = mean + log_std.exp() * noise
        gaussian_log_prob = -0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)
        # log|d tanh(u)/du| = log(1 - tanh(u)^2), written in a numerically stable form
        log_det = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
        return torch.tanh(u), (gaussian_log_prob - log_det).sum(-1)


class SAC(nn.Module):
    """SAC agent: actor, twin critics with Polyak-averaged targets, learned temperature.

    Randomness (action noise in :meth:`act` and :meth:`update`) comes from ``self.generator``
    on ``device``, seeded from torch's global RNG at construction and saved in
    :meth:`state_dict` together with the optimizer states, so that a resumed run reproduces
    an uninterrupted one exactly. :meth:`state_dict` is meant for a top-level agent (do not
    nest SAC inside another module).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        lidar_dim: int,
        max_range: float,
        cfg: SACConfig,
        device: torch.device | str,
    ):
        super().__init__()
        self.cfg = cfg
        self.device = torch.device(device)
        self.target_entropy = -float(act_dim) if cfg.target_entropy is None else cfg.target_entropy
        self.actor = Actor(obs_dim, act_dim, lidar_dim, max_range, cfg)
        self.critic = TwinQ(obs_dim, act_dim, lidar_dim, max_range, cfg)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.log_alpha = nn.Parameter(torch.tensor(math.log(cfg.init_alpha)))
        self.to(self.device)

        # fused Adam: one kernel per optimizer step instead of a Python loop over parameters
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, fused=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=cfg.alpha_lr, fused=True)
        self._critic_params = list(self.critic.parameters())
        self._target_params = list(self.target_critic.parameters())
        self.generator = torch.Generator(device=self.device)
        self._seed_generator()

    def _seed_generator(self) -> None:
        self.generator.manual_seed(int(torch.randint(0, 2**62, ())))

    @torch.no_grad()
    def act(self, obs: Tensor, deterministic: bool = False) -> Tensor:
        """Actions in [-1, 1] for a batch of observations [B, obs_dim]."""
        if deterministic:
            return torch.tanh(self.actor(obs)[0])
        return self.actor.sample(obs, self.generator)[0]

    def update(self, batch: Batch) -> dict[str, Tensor]:
        """One gradient step on critics, actor and temperature, then the target update."""
        cfg = self.cfg
        alpha = self.log_alpha.exp().detach()

        # Critic: soft Bellman target from the target critics; terminal d_t drops the bootstrap.
        with torch.no_grad():
            next_action, next_log_prob = self.actor.sample(batch.next_obs, self.generator)
            next_q = self.target_critic(batch.next_obs, next_action).min(dim=0).values
            soft_next_v = next_q - alpha * next_log_prob
            target_q = batch.reward + cfg.gamma * (1.0 - batch.terminal) * soft_next_v
        q = self.critic(batch.obs, batch.action)
        critic_loss = 0.5 * (q - target_q).pow(2).mean(dim=1).sum()
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        # Actor: maximise the soft value under the (just updated) critics. The critics are
        # frozen for this backward pass: their gradients would be discarded anyway.
        action, log_prob = self.actor.sample(batch.obs, self.generator)
        self.critic.requires_grad_(False)
        q_pi = self.critic(batch.obs, action).min(dim=0).values
        actor_loss = (alpha * log_prob - q_pi).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        self.critic.requires_grad_(True)

        # Temperature: drive the policy entropy towards the target entropy.
        alpha_loss = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()

        # Polyak averaging of the target critics.
        with torch.no_grad():
            torch._foreach_lerp_(self._target_params, self._critic_params, cfg.tau)

        return {
            "critic_loss": critic_loss.detach(),
            "actor_loss": actor_loss.detach(),
            "alpha_loss": alpha_loss.detach(),
            "alpha": self.log_alpha.detach().exp(),
            "beta": self.actor.lidar.beta.detach().squeeze(0),
            "q_mean": q.detach().mean(),
            "entropy": -log_prob.detach().mean(),
        }

    def state_dict(self) -> dict[str, Any]:  # type: ignore[override]
        """Network weights, optimizer states and the noise generator state."""
        return {
            "networks": super().state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "alpha_opt": self.alpha_opt.state_dict(),
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:  # type: ignore[override]
        """Restore :meth:`state_dict`'s contents onto this agent's device.

        A generator state saved on another device type does not fit this device's generator
        (a CPU state has 5,056 bytes, a CUDA one 16): the generator is then re-seeded from
        torch's global RNG instead, so a policy moves between device types; deterministic
        actions never draw from it. A resumed training run refuses a device change before
        it gets here, so it always restores the exact state.
        """
        super().load_state_dict(state["networks"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.alpha_opt.load_state_dict(state["alpha_opt"])
        if state["generator"].numel() == self.generator.get_state().numel():
            self.generator.set_state(state["generator"])
        else:
            self._seed_generator()
