"""Episode recorder: write a synthetic episode, read it back with rerun's chunk reader."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from agents import DiskFootprint
from mcb_maniskill.recording import EpisodeRecorder
from mcb_maniskill.rerun_entities import ObstaclePrisms

N_STEPS = 30
N_BEAMS = 16
MAX_RANGE = 3.5
LOCAL_COLLISIONS = (4, 11)
FINAL_COLLISION = N_STEPS - 1  # budget K = 3 exhausted: terminal, global reset
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
WALL = np.array([[-3.0, -3.0], [3.0, -3.0], [3.0, -2.9], [-3.0, -2.9]])
OBSTACLE_ENTITIES = ["/world/obstacles/00", "/world/obstacles/01"]


def _recorder(path: Path) -> EpisodeRecorder:
    layout = [
        ObstaclePrisms([SQUARE + [1.0, 1.0], SQUARE * 0.5 + [2.0, 1.0]], 0.5),  # an L-ish union
        ([WALL], 0.3),
    ]
    return EpisodeRecorder(
        path,
        layout,
        robot_outline=DiskFootprint(0.18).outline(),
        goal=(2.0, -1.0),
        goal_radius=0.3,
        beam_angles=np.linspace(-np.pi, np.pi, N_BEAMS, endpoint=False),
        max_range=MAX_RANGE,
        episode_name="test/ep000",
    )


def _ranges(t: int) -> np.ndarray:
    """Beams alternate between a hit and max range; t % 3 extra beams hit too."""
    ranges = np.where(np.arange(N_BEAMS) % 2 == 0, 1.0 + 0.01 * t, MAX_RANGE)
    ranges[1 : 2 * (t % 3) : 2] = 2.0
    return ranges


def _write_episode(path: Path) -> Path:
    rec = _recorder(path)
    count = 0
    for t in range(N_STEPS):
        collision = t in LOCAL_COLLISIONS or t == FINAL_COLLISION
        count += collision
        rec.log_step(
            t=t,
            sim_time=0.1 * (t + 1),
            pose=(0.05 * t, 0.02 * t, 0.1 * t),
            ranges=_ranges(t),
            action=(0.5, -0.25),
            v=0.4,
            w=-0.3,
            reward=-10.0 if collision else 0.1,
            collision_count=count,
            collision=collision,
            local_termination=t in LOCAL_COLLISIONS,
            budget_exhausted=t == FINAL_COLLISION,
            reset=t == FINAL_COLLISION,
        )
    assert len(rec) == N_STEPS
    return rec.close()


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_episode(tmp_path_factory.mktemp("rec") / "episode.rrd")


def _rows(rrd: Path, entity: str, column: str) -> list[tuple[int, object]]:
    """``(step, value)`` of ``column`` over all temporal chunks of ``entity``, sorted by step."""
    chunks = RrdReader(rrd).store().stream().filter(content=entity, is_static=False).to_chunks()
    rows = []
    for chunk in chunks:
        batch = chunk.to_record_batch()
        steps, values = batch.column("step").to_pylist(), batch.column(column).to_pylist()
        rows += zip(steps, values, strict=True)
    return sorted(rows, key=lambda row: row[0])


def _column(rrd: Path, entity: str, column: str) -> list:
    """Values of ``column`` of ``entity``, one per row, in step order."""
    return [value for _, value in _rows(rrd, entity, column)]


def test_file_is_complete_and_alone(rrd: Path):
    assert rrd.is_file()
    assert [p.name for p in rrd.parent.iterdir()] == [rrd.name]  # no .part left behind
    reader = RrdReader(rrd)
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1


def test_entities_and_timelines(rrd: Path):
    schema = RrdReader(rrd).store().schema()
    expected = {
        *OBSTACLE_ENTITIES,
        "/world/goal",
        "/world/robot",
        "/world/robot/footprint",
        "/world/trail",
        "/world/trail/steps",
        "/world/trail/collisions",
        "/world/lidar/rays",
        "/world/lidar/hits",
        "/plots/action",
        "/plots/velocity",
        "/plots/reward",
        "/plots/collision_count",
        "/events",
    }
    assert expected <= set(schema.entity_paths())
    assert sorted(c.name for c in schema.index_columns()) == ["sim_time", "step"]  # no log_time


def test_one_pose_row_per_step(rrd: Path):
    translations = _column(rrd, "/world/robot", "Transform3D:translation")
    assert len(translations) == N_STEPS
    expected = [[0.05 * t, 0.02 * t] for t in range(N_STEPS)]
    np.testing.assert_allclose(np.array(translations)[:, 0, :2], expected, atol=1e-6)


def test_lidar_hits_and_rays(rrd: Path):
    hits = _column(rrd, "/world/lidar/hits", "Points3D:positions")
    assert [len(h) for h in hits] == [int((_ranges(t) < MAX_RANGE).sum()) for t in range(N_STEPS)]
    rays = _column(rrd, "/world/lidar/rays", "LineStrips3D:strips")
    assert [len(r) for r in rays] == [1] * N_STEPS  # one centre-end zigzag strip per step
    assert len(rays[0][0]) == 2 * N_BEAMS + 1


def test_scalars(rrd: Path):
    counts = [row[0] for row in _column(rrd, "/plots/collision_count", "Scalars:scalars")]
    assert counts[-1] == 3 and len(counts) == N_STEPS
    assert _column(rrd, "/plots/action", "Scalars:scalars")[0] == [0.5, -0.25]


def test_collision_events_at_their_steps(rrd: Path):
    rows = _rows(rrd, "/events", "TextLog:text")
    collisions = sorted((step, text[0]) for step, text in rows if text[0].startswith("collision"))
    assert [step for step, _ in collisions] == [*LOCAL_COLLISIONS, FINAL_COLLISION]
    assert all("local termination" in text for _, text in collisions[:2])
    assert "budget exhausted" in collisions[2][1]
    assert [step for step, text in rows if text[0].startswith("reset")] == [FINAL_COLLISION]


def test_static_meshes_logged_once(rrd: Path):
    summary = RrdReader(rrd).store().summary().splitlines()
    for entity in OBSTACLE_ENTITIES:
        lines = [line for line in summary if line.split()[0] == entity]
        assert len(lines) == 1
        assert "rows=1" in lines[0] and "static=True" in lines[0]
        assert "Mesh3D:triangle_indices" in lines[0]


def test_rerun_rrd_verify(rrd: Path):
    cli = Path(sys.executable).with_name("rerun")
    if not cli.exists():
        cli = shutil.which("rerun")
    if cli is None:
        pytest.skip("rerun CLI not installed")
    result = subprocess.run(
        [str(cli), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stderr


def test_bad_input(tmp_path: Path):
    rec = _recorder(tmp_path / "empty.rrd")
    with pytest.raises(ValueError, match="no steps"):
        rec.close()
    assert not list(tmp_path.iterdir())

    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OSError, match="cannot create recording directory"):
        _recorder(blocker / "sub" / "ep.rrd")

    rec = _recorder(tmp_path / "bad.rrd")
    step = dict(sim_time=0.1, pose=(0, 0, 0), action=(0, 0), v=0, w=0, reward=0, collision_count=0)
    with pytest.raises(ValueError, match="beam angles"):
        rec.log_step(t=0, ranges=np.ones(N_BEAMS + 1), **step)
    rec.log_step(t=0, ranges=np.ones(N_BEAMS), **step)
    with pytest.raises(ValueError, match="does not increase"):
        rec.log_step(t=0, ranges=np.ones(N_BEAMS), **step)
    with pytest.raises(ValueError, match="polygon"):
        EpisodeRecorder(
            tmp_path / "x.rrd",
            [([SQUARE[:2]], 1.0)],
            robot_outline=DiskFootprint(0.1).outline(),
            goal=(0, 0),
            goal_radius=0.1,
            beam_angles=[0.0],
            max_range=1.0,
        )


def test_torch_inputs(tmp_path: Path):
    torch = pytest.importorskip("torch")
    rec = _recorder(tmp_path / "torch.rrd")
    rec.log_step(
        t=torch.tensor(0),
        sim_time=torch.tensor(0.1),
        pose=torch.zeros(3),
        ranges=torch.ones(N_BEAMS),
        action=torch.zeros(2),
        v=torch.tensor(0.0),
        w=torch.tensor(0.0),
        reward=torch.tensor(1.0),
        collision_count=torch.tensor(0),
        timeout=torch.tensor(True),
        reset=True,
    )
    path = rec.close()
    with pytest.raises(RuntimeError, match="closed"):
        rec.close()
    texts = _column(path, "/events", "TextLog:text")
    assert texts == [["timeout: episode truncated"], ["reset: global reset after this step"]]
