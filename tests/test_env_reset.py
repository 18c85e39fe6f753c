"""Env construction, seeding, layout families, narrow passages, partial resets and closing
of CPU vector envs."""

from __future__ import annotations

import multiprocessing as mp
import time
import warnings

import numpy as np
import pytest
import torch

from mcb_maniskill.config import ENV_IDS
from mcb_maniskill.vec_env import CpuVecEnv, make_single_env, make_vec_env
from tasks import MCBNavEnv
from tasks.geometry import Layout, point_clearance
from tasks.scenes import FAMILIES

FAMILY_OF = {
    "MCBNav-v0": "train",
    "MCBNavUnseen-v0": "unseen",
    "MCBNavHard-v0": "hard",
    "MCBNavHardUnseen-v0": "hard_unseen",
    "MCBNavHard-v1": "dense_hard",
    "MCBNavHardUnseen-v1": "dense_hard_unseen",
    "MCBNavHard-v2": "wide_dense_hard",
    "MCBNavHardUnseen-v2": "wide_dense_hard_unseen",
    "MCBNavHard-v3": "hard",
    "MCBNavHardUnseen-v3": "hard_unseen",
    "MCBNavHard-v4": "sparse_hard",
    "MCBNavHardUnseen-v4": "sparse_hard_unseen",
    "MCBNavHard-v5": "hard",
    "MCBNavHardUnseen-v5": "hard_unseen",
    "MCBNavHard-v6": "hard",
    "MCBNavHardUnseen-v6": "hard_unseen",
}
ROBOT_DIAMETER = 0.36
HALF_SIZE = MCBNavEnv.ARENA_HALF_SIZE  # the layouts the envs build


@pytest.fixture(scope="module")
def twins(nav):
    """Two separately made envs per env id, with the same layout seed."""
    return {env_id: [nav.make(env_id, layout_seed=3) for _ in range(2)] for env_id in ENV_IDS}


def snapshot(env) -> dict[str, torch.Tensor]:
    u = env.unwrapped
    return dict(
        segments=u.segments.clone(),
        valid=u.segment_valid.clone(),
        start=u.agent.pose2d.clone(),
        goal=u.goal.clone(),
    )


def kinds(layout: Layout) -> set[str]:
    return {o.kind for o in layout.obstacles}


def test_an_older_version_of_a_task_id_is_made_without_an_upgrade_warning():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        make_single_env("MCBNavHard-v0").close()
    assert not [w for w in caught if "out of date" in str(w.message)]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_same_layout_start_and_goal(twins, env_id):
    a, b = twins[env_id]
    obs_a, _ = a.reset(seed=11)
    obs_b, _ = b.reset(seed=11)
    first, second = snapshot(a), snapshot(b)
    for key in first:
        assert torch.equal(first[key], second[key]), key
    assert torch.equal(obs_a, obs_b)
    # another episode seed moves start and goal, and the layout persists
    a.reset(seed=12)
    again = snapshot(a)
    assert torch.equal(again["segments"], first["segments"])
    assert not torch.equal(again["start"], first["start"])
    assert not torch.equal(again["goal"], first["goal"])


@pytest.mark.parametrize("kwargs", [dict(layout_offset=1), dict(layout_seed=4)])
def test_other_layout_offset_or_seed_gives_another_layout(nav, twins, kwargs):
    reference = twins["MCBNav-v0"][0].unwrapped.layouts[0]
    other = nav.make("MCBNav-v0", **kwargs).unwrapped.layouts[0]
    ref_segments, other_segments = reference.segments(), other.segments()
    assert ref_segments.shape != other_segments.shape or not np.allclose(
        ref_segments, other_segments
    )


def test_unseen_family_uses_other_obstacle_kinds(twins):
    seen = {f: set() for f in FAMILIES}
    for family, make_layout in FAMILIES.items():
        for seed in range(10):
            seen[family] |= kinds(make_layout(np.random.default_rng([seed, 0]), HALF_SIZE))
    assert seen["train"].isdisjoint(seen["unseen"]), seen
    assert len(seen["train"]) >= 3 and len(seen["unseen"]) >= 3
    # the hard pair shares only its U-shaped dead ends
    assert seen["hard"] & seen["hard_unseen"] == {"trap"}, seen
    assert seen["dense_hard"] & seen["dense_hard_unseen"] == {"trap"}, seen
    assert seen["wide_dense_hard"] & seen["wide_dense_hard_unseen"] == {"trap"}, seen
    assert seen["sparse_hard"] & seen["sparse_hard_unseen"] == {"trap"}, seen
    for env_id, (env, _) in twins.items():
        assert kinds(env.unwrapped.layouts[0]) <= seen[FAMILY_OF[env_id]]


def start_gaps(env, episodes: int = 30) -> list[float]:
    """The footprint's gap to the nearest edge at the start of each of ``episodes`` resets."""
    gaps = []
    for seed in range(episodes):
        env.reset(seed=seed)
        gaps.append(env.unwrapped.footprint_gap().item())
    return gaps


def assert_starts_within_the_gap_limit(env, gaps: list[float]) -> None:
    """Every start gap lies in [SPAWN_MARGIN, START_GAP_MAX] (1 cm of slack)."""
    assert env.SPAWN_MARGIN - 0.01 <= min(gaps)
    assert max(gaps) <= env.START_GAP_MAX + 0.01


@pytest.mark.parametrize(
    ("tight", "loose"),
    [("MCBNavHard-v3", "MCBNavHard-v0"), ("MCBNavHardUnseen-v3", "MCBNavHardUnseen-v0")],
)
def test_tight_starts_lie_near_an_edge_of_the_same_layout(twins, tight, loose):
    env, reference = twins[tight][0].unwrapped, twins[loose][0].unwrapped
    assert torch.equal(env.segments, reference.segments)  # v0's layout, v0's goals
    assert np.isfinite(env.START_GAP_MAX) and not np.isfinite(reference.START_GAP_MAX)
    tight_gaps, loose_gaps = start_gaps(twins[tight][0]), start_gaps(twins[loose][0])
    assert_starts_within_the_gap_limit(env, tight_gaps)
    assert max(loose_gaps) > env.START_GAP_MAX + 0.05  # v0 starts in the open too


@pytest.mark.parametrize("env_id", ["MCBNavHard-v4", "MCBNavHardUnseen-v4"])
def test_sparse_pair_starts_closer_to_an_edge_than_v3(twins, env_id):
    env = twins[env_id][0].unwrapped
    assert env.START_GAP_MAX < twins["MCBNavHard-v3"][0].unwrapped.START_GAP_MAX
    assert_starts_within_the_gap_limit(env, start_gaps(twins[env_id][0]))


def goal_distances(env, episodes: int = 30) -> list[float]:
    """The start/goal distance of each of ``episodes`` resets."""
    distances = []
    for seed in range(episodes):
        env.reset(seed=seed)
        u = env.unwrapped
        distances.append((u.goal - u.agent.pose2d[:, :2]).norm().item())
    return distances


def assert_keeps_layout_and_starts(twins, env_id: str, reference_id: str) -> None:
    """``env_id`` builds ``reference_id``'s layout and draws its starts within the same gap."""
    env, reference = twins[env_id][0].unwrapped, twins[reference_id][0].unwrapped
    assert torch.equal(env.segments, reference.segments)
    assert env.START_GAP_MAX == reference.START_GAP_MAX
    assert_starts_within_the_gap_limit(env, start_gaps(twins[env_id][0]))


@pytest.mark.parametrize(
    ("short", "tight"),
    [("MCBNavHard-v5", "MCBNavHard-v3"), ("MCBNavHardUnseen-v5", "MCBNavHardUnseen-v3")],
)
def test_short_pair_keeps_v3s_layout_and_starts_with_nearer_goals(twins, short, tight):
    assert_keeps_layout_and_starts(twins, short, tight)
    env, reference = twins[short][0].unwrapped, twins[tight][0].unwrapped
    assert env.MIN_START_GOAL_DISTANCE < reference.MIN_START_GOAL_DISTANCE
    distances = goal_distances(twins[short][0])
    assert min(distances) >= env.MIN_START_GOAL_DISTANCE - 1e-4
    assert min(distances) < reference.MIN_START_GOAL_DISTANCE  # goals v3 never draws


@pytest.mark.parametrize(
    ("near", "short"),
    [("MCBNavHard-v6", "MCBNavHard-v5"), ("MCBNavHardUnseen-v6", "MCBNavHardUnseen-v5")],
)
def test_near_pair_keeps_v5s_layout_and_starts_and_drops_its_far_goals(twins, near, short):
    assert_keeps_layout_and_starts(twins, near, short)
    env = twins[near][0].unwrapped
    assert env.MIN_START_GOAL_DISTANCE == twins[short][0].unwrapped.MIN_START_GOAL_DISTANCE
    distances = goal_distances(twins[near][0])
    assert env.MIN_START_GOAL_DISTANCE - 1e-4 <= min(distances)
    assert max(distances) <= env.MAX_START_GOAL_DISTANCE + 1e-4
    # v5 draws goals that v6 never does
    assert max(goal_distances(twins[short][0])) > env.MAX_START_GOAL_DISTANCE


def test_a_layout_with_no_tight_start_is_refused():
    class Open(MCBNavEnv):
        START_GAP_MAX = -1.0  # no collision-free spawn point is this close to an edge

    message = r"no collision-free start/goal pair 3.5 m apart with the start within -1.0 m"
    with pytest.raises(ValueError, match=message):
        Open(num_envs=1, obs_mode="state", sim_backend="physx_cpu", render_backend="none")


def narrow_passage(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint of the layout's narrow passage and the unit direction through it."""
    by_kind = {o.kind: o for o in layout.obstacles}
    if "divider" in by_kind:  # a straight wall of pieces; the narrowest cut between pieces
        pieces = by_kind["divider"].polygons
        points = np.concatenate(pieces)
        along = np.eye(2)[np.argmax(np.ptp(points, axis=0))]
        across = np.array([-along[1], along[0]])
        spans = sorted(((p @ along).min(), (p @ along).max()) for p in pieces)
        cuts = [(end, begin) for (_, end), (begin, _) in zip(spans, spans[1:], strict=False)]
        lo, hi = min(cuts, key=lambda c: c[1] - c[0])
        return along * (lo + hi) / 2 + across * (points @ across).mean(), across
    # a corridor: two parallel boxes (a corridor divider's last two); first edge lengthwise
    walls = (
        by_kind["corridor"].polygons
        if "corridor" in by_kind
        else by_kind["corridor_divider"].polygons[-2:]
    )
    edge = walls[0][1] - walls[0][0]
    return np.concatenate(walls).mean(axis=0), edge / np.linalg.norm(edge)


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_layout_has_a_narrow_passage_the_robot_fits_through(family):
    for seed in range(8):
        layout = FAMILIES[family](np.random.default_rng([seed, 0]), HALF_SIZE)
        centre, through = narrow_passage(layout)
        width = 2 * point_clearance(centre[None], layout.segments())[0]
        assert ROBOT_DIAMETER < width <= ROBOT_DIAMETER + 0.2, (seed, width)
        # the passage is part of the one free region, and so are both of its sides
        free = layout.free_points(ROBOT_DIAMETER / 2, 0.0)
        for offset in (-0.6, 0.0, 0.6):
            point = centre + offset * through
            assert np.linalg.norm(free - point, axis=1).min() < 0.05, (seed, offset)


def test_done_cpu_env_is_reset_and_the_other_keeps_its_state():
    vec = make_vec_env("MCBNav-v0", num_envs=2, collision_budget=1)
    try:
        obs = vec.reset(seed=0)
        drive_and_idle = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])
        for _ in range(100):
            result = vec.step(drive_and_idle)
            if result.done.any():
                break
            obs = result.obs
        info = result.info
        assert result.terminated.tolist() == [True, False] and not result.truncated.any()
        # the step's own events, not those of the reset that followed
        assert info["collision"][0] or info["success"][0]
        if info["collision"][0]:
            assert info["budget_exhausted"][0] and info["collision_count"][0] == 1
        # env 1 idles: it is neither reset nor disturbed
        torch.testing.assert_close(result.obs[1], obs[1], atol=1e-4, rtol=0)
        assert torch.equal(result.final_obs[1], result.obs[1])
        # env 0: the true final observation, then a fresh episode at rest, goal far away
        assert (result.final_obs[0] - result.obs[0]).abs().max() > 0.1
        torch.testing.assert_close(result.obs[0, -2:], torch.zeros(2), atol=1e-5, rtol=0)
        assert result.obs[0, -4] >= MCBNavEnv.MIN_START_GOAL_DISTANCE - 1e-4
        idle = vec.step(torch.tensor([[-1.0, 0.0], [-1.0, 0.0]]))
        assert idle.info["collision_count"].tolist() == [0, 0]
        torch.testing.assert_close(idle.obs, result.obs, atol=1e-4, rtol=0)
    finally:
        vec.close()


def test_in_process_env_keeps_the_done_steps_info_after_its_auto_reset():
    # one env runs without worker pipes: the returned tensors are the env's own, so the
    # auto-reset that follows a done step must not write into them
    vec = make_vec_env("MCBNav-v0", num_envs=1, collision_budget=1)
    try:
        vec.reset(seed=0)
        for _ in range(200):
            result = vec.step(torch.tensor([[1.0, 0.0]]))
            if result.done.any():
                break
        assert result.terminated.tolist() == [True]
        info = {k: v.clone() for k, v in result.info.items()}
        idle = vec.step(torch.tensor([[0.0, 0.0]]))
        for key, value in info.items():
            assert torch.equal(result.info[key], value), key
        assert result.info["collision"][0] or result.info["success"][0]
        if result.info["collision"][0]:
            assert result.info["collision_count"].tolist() == [1]
        assert idle.info["collision_count"].tolist() == [0]
        assert (result.final_obs - result.obs).abs().max() > 0.1
    finally:
        vec.close()


def test_close_terminates_a_worker_that_does_not_exit(monkeypatch):
    """A worker that ignores the close command (here one that only sleeps) is stopped."""
    ctx = mp.get_context("spawn")
    parent, _child = ctx.Pipe()
    worker = ctx.Process(target=time.sleep, args=(60,), daemon=True)
    worker.start()
    vec = CpuVecEnv.__new__(CpuVecEnv)  # the worker bookkeeping only, no simulator
    vec._local, vec._conns, vec._procs = None, [parent], [worker]
    monkeypatch.setattr(CpuVecEnv, "close_timeout_s", 0.5)
    vec.close()
    assert not worker.is_alive() and worker.exitcode is not None
