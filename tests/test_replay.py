"""Replay buffer: masked inserts, ring wrap-around, sampling, checkpoints."""

import pytest
import torch

from mcb_maniskill.replay import ReplayBuffer

OBS, ACT = 3, 2


def batch(values, mask):
    """Rows tagged by value: obs = v, action = -v, reward = v, next_obs = v + 0.5."""
    v = torch.tensor(values, dtype=torch.float32)
    return (
        v[:, None].expand(-1, OBS),
        -v[:, None].expand(-1, ACT),
        v,
        (v + 0.5)[:, None].expand(-1, OBS),
        (v > 100).float(),
        torch.tensor(mask),
    )


def filled_rewards(buf):
    return buf.reward[: len(buf)].tolist()


def test_masked_inserts_keep_order():
    buf = ReplayBuffer(10, OBS, ACT, "cpu")
    buf.add(*batch([1, 2, 3, 4], [True, False, True, False]))
    assert len(buf) == 2
    assert filled_rewards(buf) == [1.0, 3.0]
    buf.add(*batch([5, 6, 7, 8], [False, False, False, False]))
    assert len(buf) == 2
    buf.add(*batch([9, 101, 11, 12], [True, True, False, True]))
    assert filled_rewards(buf) == [1.0, 3.0, 9.0, 101.0, 12.0]
    assert buf.obs[3].tolist() == [101.0] * OBS
    assert buf.action[3].tolist() == [-101.0] * ACT
    assert buf.next_obs[3].tolist() == [101.5] * OBS
    assert buf.terminal[: len(buf)].tolist() == [0.0, 0.0, 0.0, 1.0, 0.0]


def test_wrap_around_at_capacity():
    buf = ReplayBuffer(4, OBS, ACT, "cpu")
    buf.add(*batch([1, 2, 3], [True, True, True]))
    buf.add(*batch([4, 5, 6], [True, False, True]))
    assert len(buf) == 4
    assert filled_rewards(buf) == [6.0, 2.0, 3.0, 4.0]
    buf.add(*batch([7, 8, 9, 10], [True, True, True, True]))
    assert len(buf) == 4
    assert filled_rewards(buf) == [10.0, 7.0, 8.0, 9.0]


def test_sampling_only_filled_rows():
    buf = ReplayBuffer(100, OBS, ACT, "cpu")
    buf.add(*batch([1, 2, 3, 4, 5], [True, False, True, False, True]))
    g = torch.Generator().manual_seed(0)
    s = buf.sample(2000, generator=g)
    assert s.obs.shape == (2000, OBS) and s.action.shape == (2000, ACT)
    assert s.reward.shape == s.terminal.shape == (2000,)
    assert set(s.reward.tolist()) == {1.0, 3.0, 5.0}
    assert torch.equal(s.obs[:, 0], s.reward) and torch.equal(s.next_obs[:, 0], s.reward + 0.5)
    # same generator state -> same batch
    g2 = torch.Generator().manual_seed(0)
    assert torch.equal(buf.sample(2000, generator=g2).reward, s.reward)


def test_sample_empty_raises():
    buf = ReplayBuffer(5, OBS, ACT, "cpu")
    with pytest.raises(RuntimeError):
        buf.sample(4)
    buf.add(*batch([1, 2], [False, False]))
    with pytest.raises(RuntimeError):
        buf.sample(4)


def test_state_dict_round_trip():
    buf = ReplayBuffer(4, OBS, ACT, "cpu")
    buf.add(*batch([1, 2, 3, 4], [True, True, False, True]))
    buf.add(*batch([6, 7], [True, True]))
    state = buf.state_dict()
    restored = ReplayBuffer(4, OBS, ACT, "cpu")
    restored.load_state_dict(state)
    assert len(restored) == len(buf) == 4
    assert filled_rewards(restored) == filled_rewards(buf)
    more = batch([8, 9], [True, False])
    buf.add(*more)
    restored.add(*more)
    for name in ReplayBuffer._FIELDS:
        assert torch.equal(getattr(buf, name)[:4], getattr(restored, name)[:4])

    partial = ReplayBuffer(4, OBS, ACT, "cpu")
    partial.add(*batch([1], [True]))
    other = ReplayBuffer(4, OBS, ACT, "cpu")
    other.load_state_dict(partial.state_dict())
    assert filled_rewards(other) == [1.0]
    with pytest.raises(ValueError):
        ReplayBuffer(8, OBS, ACT, "cpu").load_state_dict(state)


def test_wrong_shapes_raise():
    buf = ReplayBuffer(10, OBS, ACT, "cpu")
    obs, act, rew, nxt, term, mask = batch([1, 2], [True, True])
    with pytest.raises(ValueError):
        buf.add(obs[:, :2], act, rew, nxt, term, mask)
    with pytest.raises(ValueError):
        buf.add(obs, act, rew[:1], nxt, term, mask)
    with pytest.raises(ValueError):
        buf.add(obs, act, rew, nxt, term, mask[:, None])
    with pytest.raises(ValueError):
        ReplayBuffer(1, OBS, ACT, "cpu").add(obs, act, rew, nxt, term, mask)
    assert len(buf) == 0
