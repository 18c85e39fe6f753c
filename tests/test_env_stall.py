"""The contact models: ``stall`` puts a colliding base back to its pre-step pose, ``slide``
lets PhysX push it along; the budget contract holds under both."""

from __future__ import annotations

import itertools

import pytest
import torch

MODELS = ("slide", "stall")
OVERLAP_LIMIT = -0.005  # the footprint never ends a step deeper in an obstacle than 5 mm


@pytest.fixture(scope="module")
def envs_k3(nav):
    return {m: nav.make(collision_budget=3, contact_model=m) for m in MODELS}


def random_drive(env, steps: int, seed: int) -> list[dict]:
    """Uniformly random actions with auto-reset on termination; one dict per step."""
    gen = torch.Generator().manual_seed(seed)
    obs, _ = env.reset(seed=seed)
    rows = []
    for i in range(steps):
        action = torch.rand(1, 2, generator=gen) * 2 - 1
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append(
            dict(
                obs=obs.clone(),
                reward=reward.clone(),
                terminated=terminated.item(),
                truncated=truncated.item(),
                gap=env.unwrapped.footprint_gap().item(),
                **{k: v.clone() for k, v in info.items() if isinstance(v, torch.Tensor)},
            )
        )
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + 1 + i)
    return rows


def test_stall_restores_the_pre_step_pose_on_every_collision(nav, envs_k3):
    env = envs_k3["stall"]
    u = env.unwrapped
    steps = nav.drive_into_wall(env)
    collided = [s for s in steps if s["collision"].item()]
    assert [s["collision_count"].item() for s in collided] == [1, 2, 3]
    assert [s["local_termination"].item() for s in collided] == [True, True, False]
    assert steps[-1] is collided[-1] and steps[-1]["terminated"]  # then the global reset
    # three collision steps in a row: the robot keeps driving into the wall it hit
    assert steps[-3:] == collided
    for s in collided:
        assert torch.allclose(s["after"][:, :2], s["before"][:, :2], atol=1e-4, rtol=0)
        assert abs(s["after"][0, 2] - s["before"][0, 2]) <= 1e-4
        assert torch.allclose(s["pose"][:, :2], s["before"][:, :2], atol=1e-4, rtol=0)
        # the observation is the restored state's: its LiDAR, and the base at rest
        assert torch.allclose(s["obs"][:, : u.num_beams], lidar_at(u, s["before"]), atol=1e-5)
        assert s["obs"][0, -2:].abs().max() <= 1e-6
        assert s["reward"] == -10.0 and not s["success"].item()
        assert s["gap"] >= OVERLAP_LIMIT
    # start, goal and layout stay: this is no relocation
    assert all(torch.equal(s["goal"], steps[0]["goal_before"]) for s in steps)


def lidar_at(u, pose: torch.Tensor) -> torch.Tensor:
    """The env's LiDAR with the base put at ``pose`` (the base is moved back afterwards)."""
    current = u.agent.robot.get_qpos().clone()
    u.agent.robot.set_qpos(pose)
    scan = u.lidar()
    u.agent.robot.set_qpos(current)
    return scan


def test_slide_moves_the_base_on_collision_steps(nav, envs_k3):
    """The first contact step carries the base into the wall (later pushes are blocked
    head-on); random driving slides along obstacles on collision steps."""
    steps = nav.drive_into_wall(envs_k3["slide"])
    collided = [s for s in steps if s["collision"].item()]
    assert len(collided) == 3
    assert (collided[0]["after"] - collided[0]["before"])[0, :2].norm() > 0.01
    rows = random_drive(envs_k3["slide"], 150, seed=5)
    moved = [
        (r["pose"][0, :2] - prev["pose"][0, :2]).norm() > 1e-3
        for prev, r in itertools.pairwise(rows)
        if r["collision"].item() and not (prev["terminated"] or prev["truncated"])
    ]
    assert any(moved)


@pytest.mark.parametrize("model", MODELS)
def test_budget_contract_under_random_driving(envs_k3, model):
    rows = random_drive(envs_k3[model], 150, seed=5)
    collisions = [r for r in rows if r["collision"].item()]
    assert len(collisions) >= 3
    count = 0
    for r in rows:
        count += int(r["collision"].item())
        assert r["collision_count"].item() == count
        exhausted = count >= 3
        assert r["budget_exhausted"].item() == (r["collision"].item() and exhausted)
        assert r["local_termination"].item() == (r["collision"].item() and not exhausted)
        assert r["terminated"] == (r["success"].item() or r["budget_exhausted"].item())
        assert not (r["success"].item() and r["collision"].item())
        if r["terminated"] or r["truncated"]:
            count = 0
    if model == "stall":  # after a stalled step the footprint never overlaps
        assert min(r["gap"] for r in collisions) >= OVERLAP_LIMIT


def test_same_info_keys_and_same_seed_determinism(nav, envs_k3):
    runs = {m: random_drive(envs_k3[m], 60, seed=11) for m in MODELS}
    assert runs["slide"][0].keys() == runs["stall"][0].keys()
    again = nav.make(collision_budget=3, contact_model="stall")
    for a, b in zip(runs["stall"], random_drive(again, 60, seed=11), strict=True):
        assert all(torch.equal(a[k], b[k]) for k in a if isinstance(a[k], torch.Tensor))


def test_unknown_contact_model_is_refused(nav):
    with pytest.raises(ValueError, match="unknown contact_model 'bounce'"):
        nav.make(contact_model="bounce")
