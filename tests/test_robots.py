"""Robots: the registered bases, the robot of a run (config, resume, evaluation,
recordings) and layouts that follow the footprint."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module
from mani_skill.agents.registration import REGISTERED_AGENTS
from omegaconf import OmegaConf

from agents import BoxFootprint, DiskFootprint, ScoutMini
from mcb_maniskill import episode_recording
from mcb_maniskill.checkpoint import make_agent
from mcb_maniskill.config import EvalConfig, TrainConfig, resolve
from mcb_maniskill.evaluation import evaluate_checkpoint
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object
from mcb_maniskill.trainer import train
from tasks import MCBNavEnv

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
