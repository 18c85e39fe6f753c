"""Recording real env episodes (SubEnvRecorder) and the eval CLI's bad input."""

from __future__ import annotations

import os

import pytest
import torch
from rerun.chunk import RrdReader

from mcb_maniskill.config import EvalConfig
from mcb_maniskill.episode_recording import SubEnvRecorder
from mcb_maniskill.errors import UserError
from mcb_maniskill.evaluation import evaluate_checkpoint

FORWARD = torch.tensor([[1.0, 0.0]])


def rows(path, entity: str, column: str) -> list[tuple[int, object]]:
    chunks = RrdReader(path).store().stream().filter(content=entity, is_static=False).to_chunks()
    out = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        out += zip(batch.column("step").to_pylist(), batch.column(column).to_pylist(), strict=True)
    return sorted(out, key=lambda row: row[0])


def test_recorded_env_episode_matches_the_env(nav, tmp_path):
    env = nav.make(collision_budget=3)
    env.reset(seed=0)
    nav.place(env, *nav.wall_approach(env.unwrapped.layouts[0], start_gap=0.35))
    rec = SubEnvRecorder(env, tmp_path / "ep.rrd", "test/ep")
    collision_steps, poses = [], []
    for t in range(30):
        obs, reward, terminated, truncated, info = env.step(FORWARD)
        rec.log(obs, FORWARD, reward, terminated, truncated, info)
        poses.append(info["pose"][0, :2].tolist())
        if info["collision"][0]:
            collision_steps.append(t)
        if terminated[0] or truncated[0]:
            break
    path = rec.close()
    assert len(collision_steps) == 3  # K = 3: two local terminations, then the reset

    translations = [value for _, value in rows(path, "/world/robot", "Transform3D:translation")]
    assert len(translations) == len(poses)
    assert torch.allclose(torch.tensor(translations)[:, 0, :2], torch.tensor(poses), atol=1e-5)
    events = rows(path, "/events", "TextLog:text")
    assert [s for s, text in events if text[0].startswith("collision")] == collision_steps
    assert [s for s, text in events if text[0].startswith("reset")] == [collision_steps[-1]]
    summary = RrdReader(path).store().summary().splitlines()
    layout = env.unwrapped.layouts[0]
    meshes = [line for line in summary if line.split()[0].startswith("/world/obstacles/")]
    assert len(meshes) == len(layout.all_obstacles)
    assert all("rows=1" in line and "static=True" in line for line in meshes)


def test_eval_rejects_bad_input_before_running(tmp_path):
    missing = EvalConfig(checkpoint=str(tmp_path / "missing.pt"), episodes=2)
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        evaluate_checkpoint(missing, tmp_path / "out")
    with pytest.raises(ValueError, match="record must be in"):
        evaluate_checkpoint(EvalConfig(checkpoint="x.pt", episodes=2, record=3), tmp_path)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        evaluate_checkpoint(EvalConfig(checkpoint="x.pt", episodes=0, record=1), tmp_path)
    with pytest.raises(ValueError, match="unknown env id"):
        evaluate_checkpoint(EvalConfig(checkpoint="x.pt", env_id="Nope-v0"), tmp_path)
    with pytest.raises(UserError, match=r"seed must be in \[0, 4294967246\], got -1"):
        evaluate_checkpoint(EvalConfig(checkpoint="x.pt", seed=-1), tmp_path)
    with pytest.raises(UserError, match="layout_seed must be >= 0"):
        evaluate_checkpoint(EvalConfig(checkpoint="x.pt", layout_seed=-1), tmp_path)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root ignores permission bits: use a file as "dir"
            blocker = tmp_path / "file"
            blocker.write_text("")
            locked = blocker / "sub"
        with pytest.raises(UserError, match="not writable"):
            evaluate_checkpoint(EvalConfig(checkpoint=str(missing.checkpoint)), locked)
    finally:
        (tmp_path / "locked").chmod(0o700)
