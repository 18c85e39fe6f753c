"""Cost of rerun recording on a rollout: strict evaluation episodes of one CPU env with and
without recording every episode, interleaved in the same run; prints the time ratio.

    python scripts/bench_recording.py --episodes 10 --repeats 3 [--checkpoint PATH]

Without a checkpoint the policy is a fixed random linear map (short, colliding episodes:
the per-episode cost of a recording dominates); with one, the trained policy's episodes.
"""

import argparse
import tempfile
import time
from pathlib import Path

import torch

from mcb_maniskill.checkpoint import load_policy
from mcb_maniskill.evaluation import Evaluator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--env-id", default="MCBNav-v0")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--checkpoint", type=Path, default=None)
    args = parser.parse_args()

    env_kwargs = {}
    if args.checkpoint is not None:
        agent, train_cfg = load_policy(args.checkpoint)
        env_kwargs = train_cfg.env_kwargs()

        def policy(obs: torch.Tensor) -> torch.Tensor:
            return agent.act(obs, deterministic=True)
    else:
        torch.manual_seed(0)
        weights = torch.randn(2, 40) * 0.1

        def policy(obs: torch.Tensor) -> torch.Tensor:  # a fixed, cheap, deterministic policy
            return torch.tanh(obs @ weights.T)

    evaluator = Evaluator([args.env_id], args.episodes, seed=0, **env_kwargs)
    times = {"plain": [], "recorded": []}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for mode in times:
                record = args.episodes if mode == "recorded" else 0
                start = time.perf_counter()
                metrics = evaluator.evaluate(
                    policy, torch.device("cpu"), Path(tmp) / str(repeat), record
                )[args.env_id]
                times[mode].append(time.perf_counter() - start)
        files = list(Path(tmp).rglob("*.rrd"))
    evaluator.close()
    steps = metrics.ael * args.episodes
    plain, recorded = min(times["plain"]), min(times["recorded"])
    print(
        f"{args.episodes} episodes ({steps:.0f} steps) per pass, best of {args.repeats}; "
        f"{len(files)} recordings written"
    )
    print(f"  without recording: {plain:.2f} s ({steps / plain:.0f} steps/s)")
    print(f"  recording every episode: {recorded:.2f} s ({steps / recorded:.0f} steps/s)")
    print(f"  ratio recorded / plain: {recorded / plain:.2f}x")


if __name__ == "__main__":
    main()
