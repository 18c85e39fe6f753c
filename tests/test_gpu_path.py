"""What the GPU path relies on, tested on the CPU: portable checkpoints, exact fast spawn
tables, bases clear of the layout before the first reset, the overlap backstop, evaluation
over several layouts, and gpu_check.py without CUDA."""

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from scipy import ndimage

from mcb_maniskill.checkpoint import load_policy, make_agent
from mcb_maniskill.config import TrainConfig, resolve
from mcb_maniskill.evaluation import Evaluator
from mcb_maniskill.trainer import RESUME_KEYS, _resume_state
from tasks import MCBNavEnv
from tasks.geometry import (
    has_distant_partner,
    has_partner_between,
    point_clearance,
    points_in_convex,
)
from tasks.scenes import FAMILIES

ROOT = Path(__file__).resolve().parent.parent
CUDA_GENERATOR_STATE = torch.zeros(16, dtype=torch.uint8)  # the size of a CUDA generator's


def write_checkpoint(path: Path, cfg: TrainConfig, generator_state: torch.Tensor) -> torch.Tensor:
    """A policy checkpoint of a fresh agent with ``generator_state``; its actions on a batch."""
    torch.manual_seed(0)
    agent = make_agent(cfg.num_beams + 4, cfg, torch.device("cpu"))
    state = agent.state_dict()
    state["generator"] = generator_state
    config = OmegaConf.to_container(OmegaConf.structured(cfg))
    torch.save({"step": 0, "obs_dim": cfg.num_beams + 4, "config": config, "agent": state}, path)
    obs = torch.rand(5, cfg.num_beams + 4)
    return obs, agent.act(obs, deterministic=True)


def test_a_policy_with_a_cuda_generator_state_loads_on_the_cpu(tmp_path):
    obs, actions = write_checkpoint(tmp_path / "p.pt", TrainConfig(), CUDA_GENERATOR_STATE)
    agent, _ = load_policy(tmp_path / "p.pt", "cpu")
    assert torch.equal(agent.act(obs, deterministic=True), actions)
    assert agent.generator.get_state().numel() != CUDA_GENERATOR_STATE.numel()  # re-seeded
    assert torch.isfinite(agent.act(obs)).all()


def test_a_resumed_run_refuses_a_device_change(tmp_path):
    cfg = resolve(TrainConfig(total_steps=5000, resume=True))
    stored = OmegaConf.to_container(OmegaConf.structured(cfg))
    stored["device"] = "cuda"
    state = {key: None for key in RESUME_KEYS} | {"step": 2500, "config": stored}
    torch.save(state, tmp_path / "checkpoint.pt")
    with pytest.raises(ValueError, match="device: 'cuda' -> 'cpu'"):
        _resume_state(cfg, tmp_path / "checkpoint.pt")


def dense_free_points(layout, radius: float, margin: float) -> np.ndarray:
    """``Layout.free_points`` computed over all grid points and segments."""
    n = int(round(2 * layout.half_size / 0.05))
    axis = -layout.half_size + 0.05 * (np.arange(n) + 0.5)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    clearance = point_clearance(grid, layout.segments())
    for poly in layout.polygons():
        clearance[points_in_convex(grid, poly)] = -1.0
    labels, _ = ndimage.label((clearance >= radius + 0.01).reshape(n, n))
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    return grid[(labels.ravel() == largest) & (clearance >= radius + margin)].astype(np.float32)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_spawn_tables_equal_the_dense_computation(family):
    for index, (radius, margin) in enumerate([(0.18, 0.12), (0.25, 0.0)]):
        layout = FAMILIES[family](np.random.default_rng([7, index]), 2.5)
        free = layout.free_points(radius, margin)
        assert np.array_equal(free, dense_free_points(layout, radius, margin))
        far = np.linalg.norm(free[:, None] - free[None], axis=-1).max(axis=1)
        for distance in (3.5, float(np.median(far))):  # the median: many rows fail
            assert np.array_equal(has_distant_partner(free, distance), far >= distance)
    assert has_distant_partner(np.zeros((0, 2), np.float32), 1.0).shape == (0,)


def test_partner_between_counts_the_bounds_and_never_the_point_itself():
    points = np.array([[0.0, 0.0], [2.0, 0.0], [5.0, 0.0]], np.float32)
    assert has_partner_between(points, 2.0, 2.5).tolist() == [True, True, False]
    assert has_partner_between(points, 0.0, 1.0).tolist() == [False, False, False]
    assert has_partner_between(points, 3.0, 5.0).tolist() == [True, True, True]
    assert has_partner_between(points[:0], 1.0, 2.0).shape == (0,)


def make_env(env_id="MCBNav-v0", **kwargs):
    return gym.make(
        env_id, num_envs=1, obs_mode="state", sim_backend="physx_cpu", render_backend="none",
        **kwargs,
    )  # fmt: skip


def test_bases_start_clear_of_the_layout_before_the_first_reset(monkeypatch):
    """The state that PhysX's GPU initialisation simulates: before any episode is
    initialised, each base sits at the first point of its spawn table (at qpos 0 it would
    overlap the divider in many training layouts)."""
    seen = []

    def record(env, options):
        seen.append((env.footprint_gap().item(), env.agent.pose2d[0], env.spawn_xy[0, 0]))

    monkeypatch.setattr(MCBNavEnv, "_after_reconfigure", record)
    cases = [dict(layout_offset=i) for i in range(4)] + [dict(robot_uids="rect_base")]
    for kwargs in cases:
        make_env(**kwargs).close()
    for gap, pose, spawn in seen:
        assert gap > 0.1
        assert torch.equal(pose, torch.cat([spawn, torch.zeros(1)]))


def test_the_overlap_backstop_catches_an_overlap_without_contact():
    """The contact query sees only the last substep, and it reports nothing for a base that
    PhysX has not yet simulated inside an obstacle. The backstop flags a footprint more than
    5 mm inside a wall whatever the query says, and leaves a shallower one to the query."""
    env = make_env()
    env.reset(seed=0)
    u = env.unwrapped
    env.step(torch.tensor([[-1.0, 0.0]]))  # at rest: the last substep had no contact
    x = u.ARENA_HALF_SIZE - u.agent.footprint.radius  # touching the east wall
    clear = [
        y
        for y in np.linspace(-3.0, 3.0, 61)
        if point_clearance(
            np.array([[x, y]]),
            u.layouts[0].segments()[4 * 4 :],  # the obstacles, not the walls
        )[0]
        > 0.3
    ]
    for depth, flagged in ((0.01, True), (0.003, False)):
        u.agent.robot.set_qpos(torch.tensor([[x + depth, clear[0], 0.0]]))
        gap = u.footprint_gap()
        assert gap.item() == pytest.approx(-depth, abs=1e-5)
        assert u.agent.contact_force().item() == 0.0
        assert u._collision(gap).item() is flagged
    env.close()


def constant_forward(obs: torch.Tensor) -> torch.Tensor:
    return torch.tensor([[1.0, 0.2]]).expand(len(obs), 2)


def test_evaluation_over_two_layouts_takes_the_episodes_in_turn():
    def metrics(episodes, seed, layouts=1, keep=0):
        """Metrics of ``episodes`` from ``seed`` on the layouts from ``keep`` on."""
        evaluator = Evaluator(["MCBNav-v0"], episodes, seed, layouts)
        envs = evaluator.envs["MCBNav-v0"]
        assert [env.unwrapped.layout_offset for env in envs] == list(range(layouts))
        for env in envs[:keep]:
            env.close()
        evaluator.envs["MCBNav-v0"] = envs[keep:]
        try:
            return evaluator.evaluate(constant_forward, torch.device("cpu"))["MCBNav-v0"]
        finally:
            evaluator.close()

    both = metrics(2, 5, layouts=2)
    first, second = metrics(1, 5), metrics(1, 6, layouts=2, keep=1)
    assert both.sr == (first.sr + second.sr) / 2
    assert both.ael == (first.ael + second.ael) / 2
    assert both.ans == pytest.approx((first.ans + second.ans) / 2)
    velocity = (first.av * first.ael + second.av * second.ael) / (first.ael + second.ael)
    assert both.av == pytest.approx(velocity)


@pytest.mark.parametrize("layouts", [0, 51])
def test_eval_layouts_outside_one_to_eval_episodes_are_rejected(layouts):
    with pytest.raises(ValueError, match="eval_layouts must be in"):
        resolve(TrainConfig(eval_layouts=layouts))


def test_gpu_check_without_cuda_exits_with_one_line():
    result = subprocess.run(
        [sys.executable, "scripts/gpu_check.py"], cwd=ROOT, capture_output=True, text=True
    )
    lines = (result.stdout + result.stderr).strip().splitlines()
    assert result.returncode != 0
    assert len(lines) == 1 and "CUDA" in lines[0] and "Traceback" not in lines[0]
