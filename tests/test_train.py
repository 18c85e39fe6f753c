"""End-to-end training on the CPU backend: artefacts, determinism, resume, bad input."""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_module
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from mcb_maniskill.checkpoint import CHECKPOINT, load_policy
from mcb_maniskill.config import (
    CONTACT_MODELS,
    ENV_IDS,
    MAX_SEED,
    RESET_SEED_STRIDE,
    EvalConfig,
    TrainConfig,
    check_eval,
    env_pair,
    eval_env_id,
    resolve,
)
from mcb_maniskill.errors import UserError
from mcb_maniskill.evaluation import Evaluator, evaluate_checkpoint
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object
from mcb_maniskill.sac import SACConfig
from mcb_maniskill.trainer import train
from tasks import MCBNavEnv

SHORT = [
    "total_steps=600",
    "eval_every=300",
    "eval_episodes=2",
    "learning_starts=200",
    "log_every=100",
    "method=mcb_k2_pf3",
    "seed=7",
    "sac.batch_size=32",
]


def compose_cfg(*overrides: str) -> TrainConfig:
    register_schema()
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        return to_object(compose("train", overrides=[*SHORT, *overrides]))


def read_eval(run_dir):
    with (run_dir / "eval.csv").open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("full")
    train(compose_cfg(), run_dir)
    return run_dir


def test_run_directory_has_every_artefact(full_run):
    rows = read_eval(full_run)
    assert [r["step"] for r in rows] == ["300", "300", "600", "600"]
    assert {r["env_id"] for r in rows} == {"MCBNav-v0", "MCBNavUnseen-v0"}
    for r in rows:
        sr, av, ael, ans = (float(r[k]) for k in ("sr", "av", "ael", "ans"))
        assert 0.0 <= sr <= 1.0 and 0.0 <= av <= 0.5 + 1e-3
        assert 1.0 <= ael <= 200.0 and -1.0 <= ans <= 1.0
    stats = json.loads((full_run / "replay_stats.json").read_text())
    assert stats["transitions"] == 600
    for key in ("candidate_ratio", "pf_filtered_ratio", "stored_collision_ratio"):
        assert 0.0 <= stats[key] <= 1.0
    assert stats["stored"] <= stats["transitions"]
    config = OmegaConf.load(full_run / "config.yaml")
    assert (config.method, config.collision_budget, config.pf_tau_deg) == ("mcb_k2_pf3", 2, 3.0)
    assert list((full_run / "tb").glob("events.out.tfevents.*"))
    assert sorted(p.name for p in (full_run / "checkpoints").iterdir()) == [
        "policy_step0000300.pt",
        "policy_step0000600.pt",
    ]
    agent, cfg = load_policy(full_run / CHECKPOINT)
    assert cfg.method == "mcb_k2_pf3"
    action = agent.act(torch.zeros(1, 40), deterministic=True)
    assert action.shape == (1, 2) and torch.isfinite(action).all()


def test_timeouts_bootstrap_from_the_true_final_observation(tmp_path, monkeypatch):
    """With 20-step episodes and a budget that never runs out, most episodes end by
    timeout; every non-terminal stored transition must still move the robot by at most
    one step (0.1 m) relative to its goal: a reset observation would jump to a new task."""
    import mcb_maniskill.vec_env as vec_env

    make = vec_env.make_single_env
    monkeypatch.setattr(
        vec_env, "make_single_env", lambda *a, **kw: make(*a, max_episode_steps=20, **kw)
    )
    cfg = compose_cfg(
        "method=custom",
        "collision_budget=50",
        "pf_tau_deg=null",
        "total_steps=300",
        "learning_starts=300",
        "eval_env_ids=[MCBNav-v0]",
        "eval_episodes=1",
    )
    train(cfg, tmp_path)
    buffer = torch.load(tmp_path / CHECKPOINT, weights_only=False)["buffer"]
    free = buffer["terminal"] == 0
    d, d_next = buffer["obs"][free, -4], buffer["next_obs"][free, -4]
    assert free.sum() > 200
    assert (d_next - d).abs().max() <= 0.1 + 1e-3


def test_same_seed_gives_same_eval_csv(full_run, tmp_path):
    train(compose_cfg(), tmp_path)
    assert read_eval(tmp_path) == read_eval(full_run)


def test_resume_continues_like_an_uninterrupted_run(full_run, tmp_path):
    train(compose_cfg("total_steps=300"), tmp_path)
    assert [r["step"] for r in read_eval(tmp_path)] == ["300", "300"]
    train(compose_cfg("resume=true"), tmp_path)
    assert read_eval(tmp_path) == read_eval(full_run)
    assert json.loads((tmp_path / "replay_stats.json").read_text()) == json.loads(
        (full_run / "replay_stats.json").read_text()
    )


def test_hydra_rejects_unknown_keys_and_bad_types():
    with pytest.raises(ConfigCompositionException):
        compose_cfg("no_such_key=1")
    with pytest.raises(ConfigCompositionException):
        compose_cfg("seed=abc")


@pytest.mark.parametrize(
    "override, message",
    [
        ({"method": "nope"}, "unknown method"),
        ({"env_id": "Nope-v0"}, "unknown env id"),
        ({"method": "custom", "collision_budget": 0}, "collision_budget must be >= 1"),
        ({"method": "custom", "collision_budget": 2, "pf_tau_deg": -1.0}, "pf_tau_deg"),
        ({"method": "custom", "collision_budget": 2, "pf_tau_deg": math.nan}, "pf_tau_deg"),
        ({"method": "custom"}, "explicit collision_budget"),
        ({"method": "scr", "collision_budget": 3}, "method=custom"),
        ({"eval_every": 5000, "total_steps": 1000}, "eval_every"),
        ({"eval_every": 300, "total_steps": 1000}, "multiple of eval_every"),
        ({"device": "nope"}, "unknown device"),
        ({"eval_env_ids": []}, "eval_env_ids"),
        ({"sac": SACConfig(batch_size=0)}, "sac.batch_size"),
        ({"torch_threads": 0}, "torch_threads"),
        ({"contact_model": "bounce"}, "unknown contact_model"),
        ({"env_id": "MCBNavHard-v0", "eval_env_ids": ["MCBNav-v0"]}, "never mixes task pairs"),
        ({"seed": -1}, r"seed must be in \[0, 4294\], got -1"),
        ({"eval_seed": 2**32 - 10}, r"eval_seed must be in \[0, 4294967246\]"),
        ({"layout_seed": -1}, "layout_seed must be >= 0"),
        ({"num_beams": 0}, "num_beams must be >= 1"),
        ({"lidar_range": 0.0}, "lidar_range must be a finite distance > 0"),
        ({"num_envs": 2, "buffer_size": 1}, "buffer_size"),
        ({"sac": SACConfig(actor_lr=-1e-3)}, "sac.actor_lr must be finite and > 0"),
        ({"sac": SACConfig(init_alpha=0.0)}, "sac.init_alpha must be finite and > 0"),
        ({"sac": SACConfig(init_beta=0.0)}, "sac.init_beta must be < -0.001"),
        ({"sac": SACConfig(tau=2.0)}, r"sac.tau must be in \[0, 1\], got 2.0"),
        ({"sac": SACConfig(gamma=-0.1)}, r"sac.gamma must be in \[0, 1\], got -0.1"),
    ],
)
def test_bad_config_fails_before_training(override, message):
    with pytest.raises(ValueError, match=message):
        resolve(TrainConfig(**override))


def test_the_largest_seed_accepted_keeps_every_env_reset_seed_in_range():
    """A run reseeds its envs with ``seed * RESET_SEED_STRIDE + step`` (plus ``i`` for CPU
    worker ``i``) for steps up to ``total_steps``; ``resolve`` accepts exactly the seeds for
    which all of them fit."""
    for total_steps, num_envs in ((2_500, 1), (50_000, 1), (1_000_000, 16)):
        top = total_steps + num_envs - 1
        largest = (MAX_SEED - top) // RESET_SEED_STRIDE
        cfg = dict(total_steps=total_steps, eval_every=2_500 * num_envs, num_envs=num_envs)
        resolve(TrainConfig(seed=largest, **cfg))
        assert largest * RESET_SEED_STRIDE + top <= MAX_SEED
        assert (largest + 1) * RESET_SEED_STRIDE + top > MAX_SEED
        with pytest.raises(UserError, match="seed must be in"):
            resolve(TrainConfig(seed=largest + 1, **cfg))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_evaluation_defaults_to_the_task_pair_of_the_training_env(env_id):
    cfg = resolve(TrainConfig(env_id=env_id, contact_model="stall"))
    assert env_id in cfg.eval_env_ids and len(cfg.eval_env_ids) == 2
    assert {env_pair(e) for e in cfg.eval_env_ids} == {env_pair(env_id)}
    assert cfg.env_kwargs()["contact_model"] == "stall"  # the evaluation envs' too


def test_eval_script_defaults_to_the_checkpoints_training_env():
    hard = resolve(TrainConfig(env_id="MCBNavHard-v0"))
    assert eval_env_id(EvalConfig(), hard) == "MCBNavHard-v0"
    assert eval_env_id(EvalConfig(env_id="MCBNavHardUnseen-v0"), hard) == "MCBNavHardUnseen-v0"
    with pytest.raises(UserError, match="'MCBNavUnseen-v0' is not of the task pair"):
        eval_env_id(EvalConfig(env_id="MCBNavUnseen-v0"), hard)


def test_default_run_dirs_name_the_whole_setting():
    """A run of the same method and seed under another contact model or robot gets its own
    default run dir; an evaluation without env_id goes under ``training_env``."""
    register_schema()
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):

        def run_dir(name: str, *overrides: str) -> str:
            return compose(name, list(overrides), return_hydra_config=True).hydra.run.dir

        train_dir = run_dir("train", "contact_model=stall", "robot=go2", "method=mcb_k2")
        eval_dir = run_dir("eval", "checkpoint=c.pt")
    assert train_dir == "runs/MCBNav-v0/stall/go2/mcb_k2/seed0"
    assert eval_dir.startswith("eval_runs/training_env/")


def test_config_knows_the_tasks_contact_models():
    assert CONTACT_MODELS == MCBNavEnv.CONTACT_MODELS


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_cuda_settings_without_cuda_fail_clearly():
    with pytest.raises(ValueError, match="needs CUDA"):
        resolve(TrainConfig(device="cuda"))
    with pytest.raises(ValueError, match="needs CUDA"):
        resolve(TrainConfig(sim_backend="physx_cuda"))
    with pytest.raises(ValueError, match="needs CUDA"):
        check_eval(EvalConfig(checkpoint="x.pt", device="cuda"))


def test_resume_errors(tmp_path, full_run):
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        train(compose_cfg("resume=true"), tmp_path)
    with pytest.raises(FileExistsError, match="resume=true"):
        train(compose_cfg(), full_run)  # never overwrite a finished run
    (tmp_path / CHECKPOINT).write_bytes((full_run / CHECKPOINT).read_bytes())
    with pytest.raises(ValueError, match="num_beams: 36 -> 24"):
        train(compose_cfg("resume=true", "num_beams=24"), tmp_path)
    changed = ("method=custom", "collision_budget=5", "pf_tau_deg=10", "sac.gamma=0.9")
    with pytest.raises(ValueError, match="collision_budget: 2 -> 5.*pf_tau_deg: 3.0 -> 10.0"):
        train(compose_cfg("resume=true", *changed), tmp_path)
    with pytest.raises(ValueError, match="sac.gamma: 0.99 -> 0.9"):
        train(compose_cfg("resume=true", *changed), tmp_path)
    assert not (tmp_path / "config.yaml").exists()  # nothing written for a refused resume
    with pytest.raises(ValueError, match="can only be extended"):
        train(compose_cfg("resume=true", "total_steps=300"), tmp_path)  # it is at step 600
    snapshot = max((full_run / "checkpoints").glob("policy_step*.pt"))
    (tmp_path / CHECKPOINT).write_bytes(snapshot.read_bytes())
    with pytest.raises(UserError, match="no resumable training state .*lacks buffer, builder"):
        train(compose_cfg("resume=true"), tmp_path)
    torch.save(torch.zeros(3), tmp_path / CHECKPOINT)
    with pytest.raises(UserError, match="no resumable training state .*lacks everything"):
        train(compose_cfg("resume=true"), tmp_path)
    (tmp_path / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a valid"):
        train(compose_cfg("resume=true"), tmp_path)
    with pytest.raises(FileNotFoundError):
        load_policy(tmp_path / "missing.pt")
    (tmp_path / "corrupt.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a valid"):
        load_policy(tmp_path / "corrupt.pt")


def test_a_bad_recording_setting_closes_what_was_built(tmp_path):
    with pytest.raises(ValueError, match="cannot record"):
        train(compose_cfg("num_envs=2", "record_train_episodes=1"), tmp_path)
    assert not multiprocessing.active_children()  # the env workers were shut down


def test_eval_script_uses_the_run_lidar_and_tasks(tmp_path):
    """A 12-beam, 2 m policy (16 inputs) with its own evaluation seed: evaluated from its
    checkpoint with the defaults, it gets the metrics of its training-time evaluation."""
    setting = ("num_beams=12", "lidar_range=2.0", "eval_seed=5", "eval_episodes=3")
    cfg = compose_cfg(*setting, "total_steps=300", "eval_env_ids=[MCBNav-v0]")
    (row,) = train(cfg, tmp_path)
    result = evaluate_checkpoint(
        EvalConfig(checkpoint=str(tmp_path / CHECKPOINT), episodes=3), tmp_path / "eval"
    )
    assert result["seed"] == 5 and result["env_id"] == "MCBNav-v0"  # the run's own env
    assert {k: result[k] for k in ("sr", "av", "ael", "ans")} == {
        k: row[k] for k in ("sr", "av", "ael", "ans")
    }
    other_pair = EvalConfig(checkpoint=str(tmp_path / CHECKPOINT), env_id="MCBNavHard-v0")
    with pytest.raises(UserError, match="never mixes task pairs"):
        evaluate_checkpoint(other_pair, tmp_path / "eval_hard")
    evaluator = Evaluator(["MCBNav-v0"], 1, 0, **cfg.env_kwargs())
    obs, _ = evaluator.envs["MCBNav-v0"][0].reset(seed=0)
    evaluator.close()
    assert obs.shape == (1, 16) and obs[0, :12].max() <= 2.0


def test_sweep_run_dirs_can_be_passed_back_unquoted():
    overrides = ["+experiment=main", "method=mcb_k2", "seed=0", "sac.batch_size=32"]
    register_schema()
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        name = compose(
            "train", overrides=overrides, return_hydra_config=True
        ).hydra.job.override_dirname
        path = f"multirun/main/{name}/checkpoint.pt"
        assert compose("eval", overrides=[f"checkpoint={path}"]).checkpoint == path
        run_dir = compose("train", overrides=[f"hydra.run.dir={path}"], return_hydra_config=True)
    assert run_dir.hydra.run.dir == path


def test_consecutive_sweep_runs_in_one_process_match_a_run_alone(full_run, tmp_path):
    """Hydra's joblib launcher reuses processes: two runs in a row must not see each other."""
    cmd = [
        sys.executable,
        str(Path(__file__).parents[1] / "scripts" / "train.py"),
        "-m",
        "hydra/launcher=local",
        "hydra.launcher.n_jobs=1",
        f"hydra.sweep.dir={tmp_path}",
        "hydra.sweep.subdir=${hydra.job.num}",
        *[o for o in SHORT if not o.startswith("seed=")],
        "seed=7,7",
    ]
    subprocess.run(cmd, check=True, capture_output=True, cwd=tmp_path, timeout=600)
    assert read_eval(tmp_path / "0") == read_eval(full_run)
    assert read_eval(tmp_path / "1") == read_eval(full_run)
