"""Exported policies: ONNX and torch.export programs match ``SAC.act``; metadata; the CLI
config; the example that drives the ONNX policy with onnxruntime and numpy alone."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from mcb_maniskill.checkpoint import make_agent
from mcb_maniskill.config import ExportConfig, TrainConfig, check_export
from mcb_maniskill.export import config_hash, export_checkpoint, export_policy
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object

pytestmark = pytest.mark.filterwarnings("ignore:`isinstance\\(treespec, LeafSpec\\)`:FutureWarning")

REPO = Path(__file__).resolve().parents[1]
CFG = TrainConfig(num_beams=24, lidar_range=3.0)
OBS_DIM = CFG.num_beams + 4


@pytest.fixture(scope="module")
def env(nav):
    return nav.make(**CFG.env_kwargs())


@pytest.fixture(scope="module")
def agent():
    torch.manual_seed(0)
    sac = make_agent(OBS_DIM, CFG, torch.device("cpu"))
    with torch.no_grad():
        sac.actor.lidar.raw.fill_(0.3)  # not the initial beta: the transform is exported
    return sac


@pytest.fixture(scope="module")
def exported(env, agent, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    for fmt in ("onnx", "pt2"):
        export_policy(agent, CFG, env, fmt, out / f"policy.{fmt}", step=7)
    return out


@pytest.fixture(scope="module")
def observations(env):
    """1,000 random observations (LiDAR partly beyond range) and 100 recorded from the env."""
    g = torch.Generator().manual_seed(1)
    lidar = torch.rand(1000, CFG.num_beams, generator=g) * CFG.lidar_range * 1.2
    rest = torch.rand(1000, 4, generator=g) * torch.tensor([8.0, 2 * np.pi, 0.6, np.pi])
    rest -= torch.tensor([0.0, np.pi, 0.05, np.pi / 2])
    recorded, (obs, _) = [], env.reset(seed=0)
    for _ in range(100):
        recorded.append(obs)
        obs, _, terminated, truncated, _ = env.step(torch.rand(1, 2, generator=g) * 2 - 1)
        if terminated or truncated:
            obs, _ = env.reset()
    return {"random": torch.cat([lidar, rest], dim=1), "recorded": torch.cat(recorded)}


def cmd_vel(action: torch.Tensor) -> torch.Tensor:
    """The turtlebot's command for actions in [-1, 1]: v in [0, 0.5], w in [-pi/2, pi/2]."""
    return torch.stack([(action[:, 0] + 1) * 0.25, action[:, 1] * np.pi / 2], dim=1)


@pytest.mark.parametrize("kind", ["random", "recorded"])
def test_onnx_and_pt2_give_the_deterministic_action(exported, agent, observations, kind):
    obs = observations[kind]
    expected = agent.act(obs, deterministic=True)
    assert expected.abs().max() > 0.01  # the check is not vacuous
    session = ort.InferenceSession(str(exported / "policy.onnx"))
    assert [o.name for o in session.get_outputs()] == ["action", "cmd_vel"]
    program = torch.export.load(exported / "policy.pt2").module()
    with torch.no_grad():
        runs = [program(obs), program(obs[:1])]
    runs += [
        [torch.from_numpy(a) for a in session.run(None, {"obs": o.numpy()})] for o in (obs, obs[:1])
    ]
    for (action, command), n in zip(runs, [len(obs), 1] * 2, strict=True):
        torch.testing.assert_close(action, expected[:n], atol=1e-5, rtol=0)
        torch.testing.assert_close(command, cmd_vel(expected[:n]), atol=1e-5, rtol=0)


def test_metadata_describes_the_env(exported, env):
    meta = json.loads((exported / "policy.onnx.json").read_text())
    u = env.unwrapped
    spec = meta["observation"]
    assert spec["obs_dim"] == OBS_DIM and spec["num_beams"] == CFG.num_beams
    np.testing.assert_array_equal(spec["beam_angles_rad"], u.beam_angles.numpy())
    assert spec["lidar_range_m"] == CFG.lidar_range
    assert [(e["name"], e["start"], e["stop"]) for e in spec["layout"]] == [
        ("lidar", 0, 24),
        ("goal_distance", 24, 25),
        ("goal_bearing", 25, 26),
        ("v", 26, 27),
        ("w", 27, 28),
    ]
    controller = u.agent.controller  # its bounds are float32
    for key in ("low", "high"):
        bound = getattr(controller, f"action_space_{key}").numpy()
        np.testing.assert_array_equal(np.float32(meta["action_bounds"][key]), bound)
    assert meta["control_rate_hz"] == u.control_freq == 5
    assert meta["robot"] == {
        "uid": "turtlebot2",
        "footprint": {"kind": "DiskFootprint", "radius": 0.18, "height": 0.3},
    }
    assert meta["training"]["config_sha256"] == config_hash(CFG) != config_hash(TrainConfig())
    assert meta["training"]["step"] == 7 and meta["format"] == "onnx"


def test_config_hash_names_what_the_run_learns_from():
    """A resumed, extended run keeps its hash; another seed or K does not."""
    extended = replace(CFG, total_steps=2 * CFG.total_steps, resume=True, log_every=10)
    assert config_hash(extended) == config_hash(CFG)
    assert config_hash(replace(CFG, seed=1)) != config_hash(CFG)
    assert config_hash(replace(CFG, collision_budget=3)) != config_hash(CFG)


def test_export_from_a_checkpoint(agent, tmp_path):
    """``export_checkpoint`` (what scripts/export.py runs) from a policy snapshot."""
    checkpoint = tmp_path / "policy.pt"
    config = OmegaConf.to_container(OmegaConf.structured(CFG))
    torch.save(
        {"step": 300, "obs_dim": OBS_DIM, "config": config, "agent": agent.state_dict()},
        checkpoint,
    )
    out = tmp_path / "deploy" / "actor.pt2"
    meta_path = export_checkpoint(ExportConfig(str(checkpoint), "pt2", str(out)))
    assert meta_path == tmp_path / "deploy" / "actor.pt2.json"
    assert json.loads(meta_path.read_text())["training"]["step"] == 300
    obs = torch.rand(5, OBS_DIM)
    with torch.no_grad():
        action, _ = torch.export.load(out).module()(obs)
    torch.testing.assert_close(action, agent.act(obs, deterministic=True), atol=1e-5, rtol=0)


def test_export_config_from_the_command_line():
    register_schema()
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        cfg = to_object(compose("export", overrides=["checkpoint=a.pt", "out=b.pt2", "format=pt2"]))
    assert cfg == ExportConfig("a.pt", "pt2", "b.pt2")
    with pytest.raises(ValueError, match="unknown format 'torchscript'"):
        check_export(ExportConfig("a.pt", "torchscript", "b"))


def test_example_runs_the_onnx_policy_without_torch(exported):
    """The example drives the shipped recorded episode with onnxruntime and numpy only:
    torch, gymnasium and ManiSkill cannot be imported in its process."""
    block = "import sys; sys.modules.update(torch=None, gymnasium=None, mani_skill=None)"
    run = "import runpy; sys.argv.pop(0); runpy.run_path(sys.argv[0], run_name='__main__')"
    script = REPO / "examples" / "run_exported_policy.py"
    result = subprocess.run(
        [sys.executable, "-c", f"{block}; {run}", str(script), str(exported / "policy.onnx")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "cmd_vel" in result.stdout
