"""SAC: shapes, the reciprocal LiDAR transform, update mechanics, learning, checkpoints."""

import copy
import io

import pytest
import torch

from mcb_maniskill.replay import Batch
from mcb_maniskill.sac import SAC, ReciprocalLidar, SACConfig

LIDAR, EXTRA, ACT, MAX_RANGE = 6, 4, 2, 3.5
OBS = LIDAR + EXTRA


def random_obs(n, generator=None):
    lidar = torch.rand(n, LIDAR, generator=generator) * MAX_RANGE
    return torch.cat([lidar, torch.randn(n, EXTRA, generator=generator)], dim=1)


def random_batch(n=32, seed=0):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        obs=random_obs(n, g),
        action=torch.rand(n, ACT, generator=g) * 2 - 1,
        reward=torch.randn(n, generator=g),
        next_obs=random_obs(n, g),
        terminal=(torch.rand(n, generator=g) < 0.2).float(),
    )


def make_agent(seed=0, **overrides):
    torch.manual_seed(seed)
    cfg = SACConfig(**{"hidden_dim": 32, **overrides})
    return SAC(OBS, ACT, LIDAR, MAX_RANGE, cfg, "cpu")


def test_action_shapes_and_bounds():
    agent = make_agent()
    obs = random_obs(64) * 5  # including far out-of-range inputs
    for deterministic in (False, True):
        a = agent.act(obs, deterministic=deterministic)
        assert a.shape == (64, ACT)
        assert torch.isfinite(a).all() and a.abs().max() <= 1.0
        assert not a.requires_grad
    assert torch.equal(agent.act(obs, True), agent.act(obs, True))
    assert agent.critic(obs, agent.act(obs)).shape == (2, 64)


def test_default_network_size_is_the_papers():
    agent = SAC(OBS, ACT, LIDAR, MAX_RANGE, SACConfig(), "cpu")
    linears = [m for m in agent.actor.net if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linears] == [100] * 4 + [2 * ACT]
    assert agent.target_entropy == -ACT


def test_reciprocal_transform_finite_at_range_ends_and_beta_learns():
    layer = ReciprocalLidar(LIDAR, MAX_RANGE, init_beta=-0.5)
    assert layer.beta.item() == pytest.approx(-0.5)
    obs = torch.cat([torch.zeros(1, LIDAR), torch.full((1, LIDAR), MAX_RANGE)])
    obs = torch.cat([obs, torch.ones(2, EXTRA)], dim=1)
    for raw in (-30.0, 0.0, 30.0):  # beta -> -eps, moderate, very negative
        with torch.no_grad():
            layer.raw.fill_(raw)
        out = layer(obs)
        assert torch.isfinite(out).all() and (out[:, :LIDAR] > 0).all()
        assert torch.equal(out[:, LIDAR:], obs[:, LIDAR:])
    with torch.no_grad():
        layer.raw.zero_()
    layer(obs).sum().backward()
    assert layer.raw.grad is not None and layer.raw.grad.abs().item() > 0
    with pytest.raises(ValueError):
        ReciprocalLidar(LIDAR, MAX_RANGE, init_beta=0.0)


def test_update_changes_parameters_and_moves_targets_by_tau():
    agent = make_agent(tau=0.1)
    before = copy.deepcopy(agent)
    out = agent.update(random_batch())
    for key in ("critic_loss", "actor_loss", "alpha_loss", "alpha", "beta", "q_mean", "entropy"):
        assert out[key].dim() == 0 and torch.isfinite(out[key]) and not out[key].requires_grad
    for name in ("actor", "critic"):
        for p_new, p_old in zip(
            getattr(agent, name).parameters(), getattr(before, name).parameters(), strict=True
        ):
            assert not torch.equal(p_new, p_old)
    assert agent.log_alpha.item() != before.log_alpha.item()
    assert agent.actor.lidar.beta.item() != before.actor.lidar.beta.item()
    for t_new, t_old, c_new in zip(
        agent.target_critic.parameters(),
        before.target_critic.parameters(),
        agent.critic.parameters(),
        strict=True,
    ):
        torch.testing.assert_close(t_new, 0.9 * t_old + 0.1 * c_new)
        assert not t_new.requires_grad


def test_learns_one_step_bandit():
    # one state, terminal everywhere: Q(s, a) = r(a), maximised at a = (0.5, 0.5)
    agent = make_agent(seed=1, hidden_dim=100, actor_lr=1e-3, critic_lr=1e-3, init_alpha=0.05)
    g = torch.Generator().manual_seed(1)
    n = 256
    obs = random_obs(1, g).expand(n, -1)
    for _ in range(300):
        action = torch.rand(n, ACT, generator=g) * 2 - 1
        reward = -(action - 0.5).pow(2).sum(-1)
        agent.update(Batch(obs, action, reward, obs, torch.ones(n)))
    a = agent.act(obs[:1], deterministic=True)
    assert (a - 0.5).abs().max() < 0.1, a


def test_state_dict_round_trip_reproduces_next_update():
    agent = make_agent()
    for seed in range(3):
        agent.update(random_batch(seed=seed))
    buffer = io.BytesIO()
    torch.save(agent.state_dict(), buffer)
    buffer.seek(0)
    restored = make_agent(seed=123)
    restored.load_state_dict(torch.load(buffer, weights_only=False))

    batch = random_batch(seed=7)
    out_a, out_b = agent.update(batch), restored.update(batch)
    for key in out_a:
        assert torch.equal(out_a[key], out_b[key]), key
    for p_a, p_b in zip(
        agent.state_dict()["networks"].values(),
        restored.state_dict()["networks"].values(),
        strict=True,
    ):
        assert torch.equal(p_a, p_b)
    obs = random_obs(8)
    assert torch.equal(agent.act(obs), restored.act(obs))
