"""Robots: the registered bases, the robot of a run (config, resume, evaluation,
recordings) and layouts that follow the footprint."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module
from mani_skill.agents.registration import REGISTERED_AGENTS
from omegaconf import OmegaConf

import tasks
from agents import BoxFootprint, DiskFootprint, ScoutMini
from mcb_maniskill import episode_recording
from mcb_maniskill.checkpoint import make_agent
from mcb_maniskill.config import EvalConfig, TrainConfig, resolve
from mcb_maniskill.evaluation import evaluate_checkpoint
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object
from mcb_maniskill.trainer import RESUME_KEYS, train
from tasks import MCBNavEnv
from tasks.geometry import has_distant_partner, point_clearance, polygon_edges
from tasks.scenes import FAMILIES, layout_scale, make_layout, zoom_layout

FOOTPRINTS = {
    "turtlebot2": DiskFootprint(radius=0.18),
    "rect_base": BoxFootprint(length=0.40, width=0.30),
    "scout_mini": BoxFootprint(length=0.612, width=0.580),
    "go2": BoxFootprint(length=0.70, width=0.31),
}


def write_checkpoint(path, cfg: TrainConfig, obs_dim: int = 40) -> None:
    """A policy snapshot of an untrained agent, as the trainer writes it."""
    cfg = resolve(cfg)
    agent = make_agent(obs_dim, cfg, torch.device("cpu"))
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
    write_checkpoint(tmp_path / "policy.pt", TrainConfig())
    state = {key: None for key in RESUME_KEYS} | torch.load(tmp_path / "policy.pt")
    torch.save(state, tmp_path / "checkpoint.pt")  # a training state's entries, unread here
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

ENVS = {
    env.LAYOUT_FAMILY: env
    for env in (getattr(tasks, name) for name in tasks.__all__)
    if isinstance(env, type) and issubclass(env, MCBNavEnv)
}
DIVIDERS = ("divider", "corridor_divider")  # walls across the arena, open at a passage


@functools.cache
def unit_layout(family: str):
    """Env 0's layout of ``family`` at layout seed 0, unzoomed."""
    return FAMILIES[family](np.random.default_rng([0, 0]), MCBNavEnv.ARENA_HALF_SIZE)


@functools.cache
def layout_for(robot: str, family: str):
    """The layout of ``family`` for ``robot`` (env 0's, zoomed as the env zooms it) and a
    spawn table as the env samples one from the free points for its spawn margin."""
    env, radius = ENVS[family], FOOTPRINTS[robot].bounding_radius
    layout = zoom_layout(unit_layout(family), layout_scale(radius, family))
    free = layout.free_points(radius, env.SPAWN_MARGIN)
    rng = np.random.default_rng(0)
    return layout, free[rng.choice(len(free), min(len(free), env.MAX_SPAWN_POINTS), False)]


def narrow_passages(layout) -> list[float]:
    """Width of the narrowest opening of every divider and corridor of ``layout``: the
    least distance between two of its pieces that do not touch (vertex to edge)."""

    def distance(a, b):
        return min(
            point_clearance(a, polygon_edges([b])).min(),
            point_clearance(b, polygon_edges([a])).min(),
        )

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


def test_layouts_are_drawn_for_turtlebot2_or_rect_base_and_zoomed_for_larger_bases():
    """Scale 1 (the family's own layout, bit for bit) for turtlebot2 in every family and
    rect_base in the training and unseen ones; above that, the whole layout zoomed by
    ``R / 0.25`` (training, unseen) or ``R / 0.18`` (hard families)."""
    radius = {robot: footprint.bounding_radius for robot, footprint in FOOTPRINTS.items()}
    for family, design in {
        "train": 0.25,
        "unseen": 0.25,
        "hard": 0.18,
        "hard_unseen": 0.18,
    }.items():
        assert layout_scale(radius["turtlebot2"], family) == 1.0
        assert layout_scale(radius["rect_base"], family) == max(1.0, 0.25 / design)
        for robot in ("scout_mini", "go2"):
            assert layout_scale(radius[robot], family) == pytest.approx(radius[robot] / design)
    today = unit_layout("train")
    for robot in FOOTPRINTS:  # what the env draws: the family's layout, zoomed
        scale = layout_scale(radius[robot], "train")
        rng = np.random.default_rng([0, 0])
        drawn = make_layout("train", rng, MCBNavEnv.ARENA_HALF_SIZE, scale)
        assert drawn.half_size == pytest.approx(scale * today.half_size)
        for a, b in zip(drawn.obstacles, today.obstacles, strict=True):
            for p, q in zip(a.polygons, b.polygons, strict=True):
                assert np.array_equal(p, q) if scale == 1.0 else np.allclose(p, scale * q)
    with pytest.raises(ValueError, match="unknown layout family 'nope'; use one of"):
        layout_scale(0.18, "nope")


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("robot", FOOTPRINTS)
def test_every_family_stays_solvable_for_every_robot(robot, family):
    """The spawns closest to an obstacle are collision-free at any heading; the spawn
    region (one connected free region of the footprint's bounding disk, by construction)
    holds spawns beyond both ends of every divider, so its passage joins the strips; a
    start/goal pair 3.5 m apart exists; every narrow passage is wider than the robot."""
    footprint = FOOTPRINTS[robot]
    width = 2 * footprint.radius if isinstance(footprint, DiskFootprint) else footprint.width
    layout, spawns = layout_for(robot, family)
    segments = layout.segments()
    closest = spawns[np.argsort(point_clearance(spawns, segments))[:16]]
    turns = np.random.default_rng(0).uniform(0, 1, (len(closest), 1)) + np.arange(4)
    xy = torch.from_numpy(closest.repeat(4, axis=0))  # each at 4 headings 45 degrees apart
    yaw = torch.from_numpy(turns.ravel() * np.pi / 4).float()
    rows = torch.from_numpy(segments)[None].expand(len(xy), -1, -1)
    valid = torch.ones(rows.shape[:2], dtype=torch.bool)
    assert footprint.gap(xy, yaw, rows, valid).min() > 0
    scale = layout_scale(footprint.bounding_radius, family)
    dividers = [o for o in layout.obstacles if o.kind in DIVIDERS]
    assert len(dividers) == {"train": 1, "unseen": 0}.get(family, 2)  # hard families: 2
    for divider in dividers:
        points = np.concatenate(divider.polygons)
        axis = int(np.argmin(np.ptp(points, axis=0)))  # across the divider
        offset = spawns[:, axis] - np.median(points[:, axis])
        assert (offset < -0.7 * scale).any() and (offset > 0.7 * scale).any()  # past corridors
    assert has_distant_partner(spawns, MCBNavEnv.MIN_START_GOAL_DISTANCE).any()
    passages = narrow_passages(layout)
    assert passages and min(passages) > width
