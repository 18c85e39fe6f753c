"""Robots: the registered bases, the robot of a run (config, resume, evaluation,
recordings) and layouts that follow the footprint."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module
from mani_skill.agents.registration import REGISTERED_AGENTS
from omegaconf import OmegaConf
from scipy import ndimage

from agents import BoxFootprint, DiskFootprint, ScoutMini
from mcb_maniskill import episode_recording
from mcb_maniskill.checkpoint import make_agent
from mcb_maniskill.config import EvalConfig, TrainConfig, resolve
from mcb_maniskill.evaluation import evaluate_checkpoint
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object
from mcb_maniskill.trainer import train
from tasks import MCBNavEnv
from tasks.geometry import point_clearance, points_in_convex
from tasks.scenes import FAMILIES, layout_scale, make_layout

FOOTPRINTS = {
    "turtlebot2": DiskFootprint(radius=0.18),
    "rect_base": BoxFootprint(length=0.40, width=0.30),
    "scout_mini": BoxFootprint(length=0.612, width=0.580),
    "go2": BoxFootprint(length=0.70, width=0.31),
}


def write_checkpoint(path, cfg: TrainConfig, obs_dim: int = 40) -> None:
    """A policy snapshot of an untrained agent, as the trainer writes it."""
    cfg = resolve(cfg)
    agent = make_agent(obs_dim, cfg.num_beams, cfg, torch.device("cpu"))
    config = OmegaConf.to_container(OmegaConf.structured(cfg))
    torch.save({"step": 0, "obs_dim": obs_dim, "config": config, "agent": agent.state_dict()}, path)


def test_bases_have_their_footprints_and_the_papers_bounds():
    assert MCBNavEnv.SUPPORTED_ROBOTS == list(FOOTPRINTS)
    for uid, footprint in FOOTPRINTS.items():
        base = REGISTERED_AGENTS[uid].agent_cls
        assert base.footprint == footprint
        assert base.action_bounds() == ([0.0, -np.pi / 2], [0.5, np.pi / 2])


def test_robot_is_a_config_key_and_an_unknown_robot_fails_in_one_line():
    register_schema()
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        cfg = to_object(compose("train", overrides=["robot=scout_mini"]))
    assert cfg.env_kwargs()["robot_uids"] == "scout_mini"
    with pytest.raises(ValueError) as err:
        resolve(TrainConfig(robot="nope"))
    assert str(err.value) == (
        "unknown robot 'nope'; use one of ['turtlebot2', 'rect_base', 'scout_mini', 'go2']"
    )


def test_resume_refuses_another_robot(tmp_path):
    write_checkpoint(tmp_path / "checkpoint.pt", TrainConfig())
    with pytest.raises(ValueError, match="robot: 'turtlebot2' -> 'scout_mini'"):
        train(TrainConfig(robot="scout_mini", resume=True), tmp_path)


def test_evaluation_and_its_recordings_use_the_run_robot(tmp_path, monkeypatch):
    outlines = []

    class Recorder(episode_recording.EpisodeRecorder):
        def __init__(self, *args, **kwargs):
            outlines.append(kwargs["robot_outline"])
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(episode_recording, "EpisodeRecorder", Recorder)
    write_checkpoint(tmp_path / "policy.pt", TrainConfig(robot="scout_mini"))
    cfg = EvalConfig(checkpoint=str(tmp_path / "policy.pt"), episodes=1, record=1)
    evaluate_checkpoint(cfg, tmp_path / "eval")
    (outline,) = outlines
    np.testing.assert_array_equal(outline, ScoutMini.footprint.outline())
    assert (tmp_path / "eval" / "recordings" / "MCBNav-v0_ep000.rrd").is_file()


# -- layouts that follow the footprint (geometry only) -----------------------------------

LAYOUT_SEEDS = (0, 1)
RESOLUTION = 0.05  # the spawn grid's


def layout_for(robot: str, family: str, seed: int):
    """Env 0's layout of ``family`` for ``robot`` as the env draws it, and its rng."""
    rng = np.random.default_rng([seed, 0])
    scale = layout_scale(FOOTPRINTS[robot].bounding_radius)
    return make_layout(family, rng, MCBNavEnv.ARENA_HALF_SIZE, scale), rng


def free_regions(layout, clearance: float) -> np.ndarray:
    """Connected-region labels of the spawn grid's cells that lie outside every obstacle
    and at least ``clearance`` from every edge (0: not free)."""
    n = round(2 * layout.half_size / RESOLUTION)
    axis = (np.arange(n) + 0.5) * RESOLUTION - layout.half_size
    cells = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)
    inside = np.any([points_in_convex(cells, p) for p in layout.polygons()], axis=0)
    free = (point_clearance(cells, layout.segments()) >= clearance) & ~inside
    return ndimage.label(free.reshape(n, n))[0]


def narrow_passages(layout) -> list[float]:
    """Width of the narrowest opening of every divider and corridor of ``layout``: the
    least distance between two of its pieces that do not touch (vertex to edge)."""

    def distance(a, b):
        edges = [np.hstack([p, np.roll(p, -1, axis=0)]) for p in (a, b)]
        return min(point_clearance(a, edges[1]).min(), point_clearance(b, edges[0]).min())

    return [  # pieces that touch are one wall
        min(
            d
            for i, p in enumerate(o.polygons)
            for q in o.polygons[i + 1 :]
            if (d := distance(p, q)) > 1e-6
        )
        for o in layout.obstacles
        if "divider" in o.kind or "corridor" in o.kind
    ]


@pytest.mark.parametrize("robot", ["turtlebot2", "rect_base"])
def test_the_reference_robots_get_todays_layouts_bit_for_bit(robot):
    assert layout_scale(FOOTPRINTS[robot].bounding_radius) == 1.0
    for family, draw in FAMILIES.items():
        for seed in LAYOUT_SEEDS:
            today = draw(np.random.default_rng([seed, 0]), MCBNavEnv.ARENA_HALF_SIZE)
            layout, _ = layout_for(robot, family, seed)
            assert layout.half_size == today.half_size
            assert layout.segments().tobytes() == today.segments().tobytes()


RECT_BASE_IN_HARD = pytest.mark.xfail(
    strict=False,
    reason="rect_base's bounding disk (0.50 m) does not pass the hard families' 0.5 m "
    "passages, so a strip may hold no start/goal pair 3.5 m apart; its layouts stay as drawn",
)


@pytest.mark.parametrize(
    "robot, family",
    [
        pytest.param(r, f, marks=RECT_BASE_IN_HARD if (r, f[:4]) == ("rect_base", "hard") else ())
        for r in FOOTPRINTS
        for f in FAMILIES
    ],
)
def test_every_family_stays_solvable_for_every_robot(robot, family):
    """Spawn points are collision-free at any heading and lie in one connected free region
    of the footprint's bounding disk, some are far enough apart for a task, and every
    narrow passage is wider than the robot."""
    footprint = FOOTPRINTS[robot]
    radius = footprint.bounding_radius
    width = 2 * radius if isinstance(footprint, DiskFootprint) else footprint.width
    for seed in LAYOUT_SEEDS[: 1 + (robot == "turtlebot2")]:  # grids of zoomed ones are big
        layout, rng = layout_for(robot, family, seed)
        free = layout.free_points(radius, MCBNavEnv.SPAWN_MARGIN)
        free = free[rng.choice(len(free), min(len(free), MCBNavEnv.MAX_SPAWN_POINTS), False)]
        segments = torch.from_numpy(layout.segments())[None].expand(len(free), -1, -1)
        yaw = torch.from_numpy(rng.uniform(-np.pi, np.pi, len(free))).float()
        valid = torch.ones(segments.shape[:2], dtype=torch.bool)
        assert footprint.gap(torch.from_numpy(free), yaw, segments, valid).min() > 0
        cell = np.floor((free + layout.half_size) / RESOLUTION).astype(int)
        regions = free_regions(layout, radius + 0.01)[cell[:, 0], cell[:, 1]]
        assert regions.min() > 0 and len(np.unique(regions)) == 1
        far = np.linalg.norm(free[:, None] - free[None], axis=-1).max(axis=1)
        assert far.max() >= MCBNavEnv.MIN_START_GOAL_DISTANCE  # the env can draw a task
        passages = narrow_passages(layout)
        assert passages and min(passages) > width
