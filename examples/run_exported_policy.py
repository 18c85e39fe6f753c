"""Drive an exported ONNX policy through a recorded episode with onnxruntime and numpy only:
`python examples/run_exported_policy.py policy.onnx [episode.npz]`.

`policy.onnx` comes from `scripts/export.py ... format=onnx out=policy.onnx` (its
metadata `policy.onnx.json` beside it); the episode defaults to the shipped
`examples/episode.npz` (made by `record_episode.py`). Each step turns the recorded
laser scan, goal and odometry into the policy's observation with `scan_to_obs`, as a
robot's control loop would, and prints the velocity command. The episode is replayed
open loop: its scans do not depend on the commands printed here.
"""

import sys
from pathlib import Path

import numpy as np
import onnxruntime as ort

from mcb_maniskill.deploy import load_metadata, scan_to_obs


def main(policy: Path, episode: Path) -> None:
    meta = load_metadata(policy)
    session = ort.InferenceSession(str(policy), providers=["CPUExecutionProvider"])
    data = np.load(episode)
    print(f"robot {meta['robot']['uid']}, {meta['control_rate_hz']} Hz, {len(data['v'])} steps")
    beams = meta["observation"]["num_beams"]
    difference = []  # from the env's own observation, where the policy's layout is the env's
    for t in range(len(data["v"])):
        obs = scan_to_obs(
            data["ranges"][t],
            float(data["angle_min"]),
            float(data["angle_increment"]),
            float(data["range_max"]),
            data["goal_xy"][t],
            float(data["v"][t]),
            float(data["w"][t]),
            meta,
        )
        action, cmd_vel = session.run(None, {"obs": obs[None]})
        print(f"step {t:3d}: cmd_vel v={cmd_vel[0, 0]:.3f} m/s, w={cmd_vel[0, 1]:+.3f} rad/s")
        if obs.shape == data["obs"][t].shape:
            difference.append(np.abs(obs - data["obs"][t]))
    if difference:
        difference = np.array(difference)
        print(
            f"largest difference from the env's observation: LiDAR "
            f"{difference[:, :beams].max():.3f} m (mean {difference[:, :beams].mean():.3f} m; "
            f"sector minima of the scan against the env's single rays), other entries "
            f"{difference[:, beams:].max():.1e}"
        )


if __name__ == "__main__":
    here = Path(__file__).with_name("episode.npz")
    main(Path(sys.argv[1]), Path(sys.argv[2]) if len(sys.argv) > 2 else here)
