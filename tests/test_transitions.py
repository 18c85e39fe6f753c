"""Budget-aware transition construction on hand-built event sequences."""

import math

import pytest
import torch

from mcb_maniskill.transitions import EARLY_STEPS, TransitionBuilder

FREE, COLL, SUCC, TIMEOUT = "free", "coll", "succ", "timeout"


def run(events, pf_tau_deg=None, headings_deg=None, dones=None):
    """Feed a single-env event sequence; returns (terminal list, store list, builder)."""
    b = TransitionBuilder(1, "cpu", pf_tau_deg=pf_tau_deg)
    headings_deg = headings_deg or [0.0] * len(events)
    terminals, stores = [], []
    for i, (e, h) in enumerate(zip(events, headings_deg, strict=True)):
        done = e in (SUCC, TIMEOUT) if dones is None else dones[i]
        d, s = b.step(
            torch.tensor([e == SUCC]),
            torch.tensor([e == COLL]),
            torch.tensor([math.radians(h)]),
            torch.tensor([done]),
        )
        assert d.dtype == torch.float32 and s.dtype == torch.bool
        terminals.append(d.item())
        stores.append(s.item())
    return terminals, stores, b


def test_collision_then_collision_both_stored_and_terminal():
    d, s, _ = run([COLL, COLL])
    assert d == [1.0, 1.0]
    assert s == [True, True]


def test_collision_then_free_step_is_dropped_bridge():
    d, s, _ = run([FREE, COLL, FREE, FREE])
    assert d == [0.0, 1.0, 0.0, 0.0]
    assert s == [True, True, False, True]


def test_success_terminal_and_timeout_not_terminal_both_stored():
    d, s, _ = run([FREE, SUCC, FREE, TIMEOUT])
    assert d == [0.0, 1.0, 0.0, 0.0]
    assert s == [True, True, True, True]


def test_success_or_timeout_right_after_collision_is_a_bridge():
    d, s, _ = run([COLL, SUCC])
    assert (d, s) == ([1.0, 1.0], [True, False])
    d, s, _ = run([COLL, TIMEOUT])
    assert (d, s) == ([1.0, 0.0], [True, False])


def test_k1_collision_with_done_starts_a_fresh_episode():
    # SCR: every collision resets the env, so the step after it is not a bridge.
    events = [FREE, COLL, FREE, COLL, FREE]
    dones = [False, True, False, True, False]
    d, s, _ = run(events, dones=dones)
    assert d == [0.0, 1.0, 0.0, 1.0, 0.0]
    assert s == [True] * 5


@pytest.mark.parametrize(
    ("tau", "headings", "expected"),
    [
        (3.0, [10.0, 11.0, 14.0, 15.0], [True, False, True, False]),
        # the reference is the previous collision, stored or not: 10 -> 12 -> 14 each < 3
        (3.0, [10.0, 12.0, 14.0, 16.0], [True, False, False, False]),
        (3.0, [10.0, 13.0, 7.0, 7.0], [True, True, True, False]),  # |change| >= tau stored
        (3.0, [359.0, 1.0], [True, False]),  # wrap-around: a 2 deg change
        (1.0, [359.0, 1.0], [True, True]),
        (3.0, [-179.0, 179.0], [True, False]),  # a 2 deg change across +-180
    ],
)
def test_pose_change_filter(tau, headings, expected):
    d, s, b = run([COLL] * len(headings), pf_tau_deg=tau, headings_deg=headings)
    assert s == expected
    assert d == [1.0] * len(headings)  # filtered collisions keep d_t = 1
    assert b.stats.to_dict()["pf_filtered"] == expected.count(False)


def test_first_collision_always_stored_with_pf_and_reference_survives_free_steps():
    # heading 0 would equal the initial buffer value; the first collision is stored anyway
    events = [FREE, COLL, FREE, FREE, COLL, FREE, COLL]
    headings = [0.0, 0.0, 30.0, 60.0, 1.0, 5.0, 10.0]
    d, s, _ = run(events, pf_tau_deg=3.0, headings_deg=headings)
    assert s == [True, True, False, True, False, False, True]
    assert d == [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0]


def test_pf_state_reset_on_done():
    # second episode's first collision has the same heading as the last one: still stored
    events = [COLL, COLL, FREE, COLL]
    dones = [False, True, False, False]
    _, s, _ = run(events, pf_tau_deg=3.0, headings_deg=[5.0, 20.0, 20.0, 20.0], dones=dones)
    assert s == [True, True, True, True]


def test_statistics_equal_hand_counts():
    events = [FREE, COLL, COLL, FREE, COLL, FREE, SUCC, COLL, COLL, TIMEOUT]
    headings = [0.0, 0.0, 1.0, 1.0, 10.0, 10.0, 10.0, 50.0, 51.0, 51.0]
    _, s, b = run(events, pf_tau_deg=3.0, headings_deg=headings)
    # stores:  T     T     F(pf) F(br) T     F(br) T     T     F(pf) F(br)
    assert s == [True, True, False, False, True, False, True, True, False, False]
    stats = b.stats.to_dict()
    assert stats == {
        "transitions": 10,
        "collision_candidates": 5,
        "pf_filtered": 2,
        "stored": 5,
        "stored_collisions": 3,
        "candidate_ratio": 0.5,
        "pf_filtered_ratio": 0.4,
        "stored_collision_ratio": 0.6,
        "episodes": 2,
        "early_window_steps": EARLY_STEPS,
        "early_episodes": 2,
        "early_collisions": 5,
        "early_collisions_per_episode": 2.5,
        "local_collisions": 5,
        "repeat_collisions": 2,
        "repeat_share": 0.4,
    }
    assert all(type(v) in (int, float) for v in stats.values())


def test_early_window_counts_stop_after_early_steps():
    b = TransitionBuilder(2, "cpu")
    t = torch.tensor
    no, both = t([False, False]), t([True, True])
    for _ in range(EARLY_STEPS // 2):  # 2 envs: EARLY_STEPS transitions, all early
        b.step(no, both, t([0.0, 0.0]), both)
    b.step(no, both, t([0.0, 0.0]), both)  # the first step after the window
    stats = b.stats.to_dict()
    assert stats["episodes"] == EARLY_STEPS + 2
    assert stats["early_episodes"] == stats["early_collisions"] == EARLY_STEPS
    assert stats["early_collisions_per_episode"] == 1.0
    assert (
        stats["local_collisions"] == stats["repeat_collisions"] == 0
    )  # each one ended its episode


def test_repeat_collisions_count_only_a_local_collision_then_a_collision():
    # K = 3: local, repeat (local), budget-ending; then a local one truncated at a boundary
    events = [COLL, COLL, COLL, FREE, COLL, COLL]
    dones = [False, False, True, False, True, False]
    _, _, b = run(events, dones=dones)
    stats = b.stats.to_dict()
    assert (stats["local_collisions"], stats["repeat_collisions"]) == (3, 2)
    assert stats["repeat_share"] == pytest.approx(2 / 3)


def test_state_without_episode_counters_loads_as_zero():
    b = TransitionBuilder(1, "cpu")
    no, yes = torch.tensor([False]), torch.tensor([True])
    b.step(no, yes, torch.tensor([0.0]), no)
    state = b.state_dict()
    for key in ("episodes", "early_episodes", "early_collisions", "local_collisions"):
        del state["stats"][key]
    restored = TransitionBuilder(1, "cpu")
    restored.load_state_dict(state)
    stats = restored.stats.to_dict()
    assert (stats["transitions"], stats["collision_candidates"]) == (1, 1)
    assert stats["episodes"] == stats["early_episodes"] == 0


def test_ratios_zero_when_empty():
    stats = TransitionBuilder(3, "cpu").stats.to_dict()
    assert stats["candidate_ratio"] == stats["pf_filtered_ratio"] == 0.0
    assert stats["stored_collision_ratio"] == 0.0


def test_batched_envs_are_independent():
    b = TransitionBuilder(3, "cpu", pf_tau_deg=3.0)
    t = torch.tensor
    # env0: coll, free (bridge); env1: coll, coll (1 deg: filtered); env2: coll+done, free
    d, s = b.step(t([False] * 3), t([True] * 3), t([0.0] * 3), t([False, False, True]))
    assert d.tolist() == [1.0] * 3 and s.tolist() == [True] * 3
    d, s = b.step(
        t([False] * 3), t([False, True, False]), t([0.0, math.radians(1.0), 0.0]), t([False] * 3)
    )
    assert d.tolist() == [0.0, 1.0, 0.0]
    assert s.tolist() == [False, False, True]
    stats = b.stats.to_dict()
    assert (stats["transitions"], stats["collision_candidates"], stats["pf_filtered"]) == (6, 4, 1)
    assert (stats["stored"], stats["stored_collisions"]) == (4, 3)


def test_state_dict_round_trip_and_shape_check():
    b = TransitionBuilder(2, "cpu", pf_tau_deg=3.0)
    t = torch.tensor
    b.step(t([False, False]), t([True, False]), t([0.5, 0.0]), t([False, False]))
    restored = TransitionBuilder(2, "cpu", pf_tau_deg=3.0)
    restored.load_state_dict(b.state_dict())
    assert restored.stats.to_dict() == b.stats.to_dict()
    args = (t([False, False]), t([True, True]), t([0.51, 0.0]), t([False, False]))
    for x, y in zip(b.step(*args), restored.step(*args), strict=True):
        assert torch.equal(x, y)
    with pytest.raises(ValueError):
        b.step(t([False]), t([True]), t([0.0]), t([False]))
