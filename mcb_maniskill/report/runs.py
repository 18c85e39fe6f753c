"""Reading run directories: one :class:`Run` per directory that holds an ``eval.csv``.

A run directory needs only three files, the ones a committed run summary keeps:

- ``config.yaml`` (or Hydra's ``.hydra/config.yaml``): the resolved training config, at
  least ``method``, ``seed`` and ``collision_budget``; fields an older file lacks take
  :class:`~mcb_maniskill.config.TrainConfig`'s defaults (e.g. ``contact_model: slide``, the
  physics of every run before the field existed), and fields the schema lacks are kept;
- ``eval.csv`` (``step,env_id,sr,av,ael,ans``, one row per evaluation checkpoint and env);
- optionally ``replay_stats.json`` (the counters of
  :class:`mcb_maniskill.transitions.ReplayStats`, ratios as fractions).

SR is a fraction in [0, 1]; a threshold is reached at the first checkpoint with
``sr >= threshold``.
"""

from __future__ import annotations

import csv
import json
import logging
import math
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from omegaconf import DictConfig, OmegaConf

from ..config import ENV_IDS, LENGTH_AND_LOGGING_FIELDS, TrainConfig, flat_fields
from ..errors import UserError

logger = logging.getLogger(__name__)

METRICS = ("sr", "av", "ael", "ans")
EVAL_COLUMNS = ("step", "env_id", *METRICS)
THRESHOLDS = (0.5, 0.7, 0.8)
BASELINE = "SCR"
REPLAY_KEYS = (
    "collision_candidates",
    "candidate_ratio",
    "pf_filtered_ratio",
    "stored_collision_ratio",
)
OPTIONAL_REPLAY_KEYS = (
    "transitions",
    "stored",
    "pf_filtered",
    "episodes",
    "early_collisions_per_episode",
    "local_collisions",
    "repeat_share",
)
"""Counters read where a ``replay_stats.json`` has them (older runs lack the episode ones)."""
_SR_EPS = 1e-9  # SR values are ratios of small integers; absorb float round-off
METHOD_FIELDS = frozenset({"method", "collision_budget", "pf_tau_deg", "seed"})
"""Config fields that tell the runs of one condition apart; the others (but for run length and
logging) are the condition: the common training setting that its methods are compared under."""


class ReportError(UserError):
    """A sweep or run directory that cannot be reported on (bad input to the report)."""


@dataclass(frozen=True)
class Curve:
    """Evaluation metrics of one run in one env, sorted by training step."""

    steps: np.ndarray
    metrics: dict[str, np.ndarray]

    def final(self, metric: str) -> float:
        return float(self.metrics[metric][-1])

    def until(self, horizon: float) -> Curve:
        """The evaluations at steps <= ``horizon``."""
        keep = self.steps <= horizon
        return Curve(self.steps[keep], {m: v[keep] for m, v in self.metrics.items()})

    def first_step_reaching(self, threshold: float) -> int | None:
        """First training step with SR >= ``threshold``, or None if never reached."""
        hits = np.flatnonzero(self.metrics["sr"] >= threshold - _SR_EPS)
        return int(self.steps[hits[0]]) if hits.size else None


@dataclass(frozen=True)
class Run:
    """One training run: its settings, evaluation curves per env and replay counters."""

    path: Path
    method: str
    seed: int
    budget: int
    tau: float | None
    eval_every: int
    curves: dict[str, Curve]
    replay: dict[str, float] | None
    setting: tuple[tuple[str, str], ...]  # the condition's config fields (JSON values)


def method_label(method: str, budget: int, tau: float | None) -> str:
    """Paper name of a method: the preset's name, else one derived from K and tau.

    ``scr`` -> ``SCR``, ``mcb_k2_pf3`` -> ``MCB-K2-PF3``; a ``custom`` run with K = 5 and
    tau = 2 -> ``MCB-K5-PF2``, K = 1 without filter -> ``SCR``.
    """
    derived = ("SCR" if budget == 1 else f"MCB-K{budget}") + ("" if tau is None else f"-PF{tau:g}")
    if method == "custom":
        return derived
    label = method.upper().replace("_", "-")
    if label != derived:
        logger.warning("preset %s ran with K=%d, tau=%s (%s)", method, budget, tau, derived)
    return label


def config_path(run_dir: Path) -> Path:
    """A run directory's ``config.yaml``, else Hydra's ``.hydra/config.yaml``."""
    for path in (run_dir / "config.yaml", run_dir / ".hydra" / "config.yaml"):
        if path.is_file():
            return path
    raise ReportError("no config.yaml or .hydra/config.yaml")


def _read_config(run_dir: Path) -> DictConfig:
    return OmegaConf.load(config_path(run_dir))


def _read_curves(path: Path) -> dict[str, Curve]:
    by_env: dict[str, dict[int, list[float]]] = {}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = set(EVAL_COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ReportError(f"eval.csv lacks columns {sorted(missing)}")
        for row in reader:  # a re-evaluated step (resumed run) keeps its last row
            step = int(float(row["step"]))
            by_env.setdefault(row["env_id"], {})[step] = [float(row[m]) for m in METRICS]
    if not by_env:
        raise ReportError("eval.csv has no rows")
    curves = {}
    for env_id, rows in by_env.items():
        steps = sorted(rows)
        values = np.array([rows[s] for s in steps], dtype=float)
        curves[env_id] = Curve(np.array(steps), dict(zip(METRICS, values.T, strict=True)))
    return curves


def _read_replay(path: Path) -> dict[str, float] | None:
    if not path.is_file():
        logger.warning("%s: no replay_stats.json", path.parent)
        return None
    stats = json.loads(path.read_text())
    missing = set(REPLAY_KEYS) - set(stats)
    if missing:
        raise ReportError(f"replay_stats.json lacks {sorted(missing)}")
    return {k: float(stats[k]) for k in (*REPLAY_KEYS, *OPTIONAL_REPLAY_KEYS) if k in stats}


def _setting(cfg: DictConfig) -> tuple[tuple[str, str], ...]:
    """The condition fields of a config, defaults filled in; keys the schema lacks are kept."""
    schema = OmegaConf.structured(TrainConfig)
    OmegaConf.set_struct(schema, False)
    values = flat_fields(OmegaConf.merge(schema, cfg))
    ignored = METHOD_FIELDS | LENGTH_AND_LOGGING_FIELDS
    return tuple((k, json.dumps(v)) for k, v in sorted(values.items()) if k not in ignored)


def load_run(run_dir: Path) -> Run:
    """Read one run directory; raises :class:`ReportError` when it is incomplete (missing
    files or keys) or unfinished (no evaluation at its last checkpoint step yet, e.g. a sweep still
    running), so that partial curves never enter the tables."""
    cfg = _read_config(run_dir)
    for key in ("method", "seed", "collision_budget"):
        if cfg.get(key) is None:
            raise ReportError(f"config has no {key!r}")
    tau = cfg.get("pf_tau_deg")
    tau = None if tau is None else float(tau)
    budget = int(cfg.collision_budget)
    curves = _read_curves(run_dir / "eval.csv")
    every = int(cfg.get("eval_every") or TrainConfig.eval_every)
    last = min(int(c.steps[-1]) for c in curves.values())
    if cfg.get("total_steps") is not None:
        final = int(cfg.total_steps) // every * every  # the trainer's last evaluation step
        if last < final:
            raise ReportError(f"unfinished run: last evaluation at step {last} of {final}")
    replay = _read_replay(run_dir / "replay_stats.json")
    return Run(
        path=run_dir,
        method=method_label(str(cfg.method), budget, tau),
        seed=int(cfg.seed),
        budget=budget,
        tau=tau,
        eval_every=every,
        curves=curves,
        replay=replay,
        setting=_setting(cfg),
    )


def read_runs(sweep_dir: Path) -> list[Run]:
    """Every readable run at any depth below ``sweep_dir``, whatever its setting; unreadable
    runs are skipped with a warning. Raises :class:`ReportError` when there is none."""
    if not sweep_dir.is_dir():
        what = "is not a directory" if sweep_dir.exists() else "does not exist"
        raise ReportError(f"sweep directory {sweep_dir} {what}")
    run_dirs = sorted(p.parent for p in sweep_dir.rglob("eval.csv"))
    if not run_dirs:
        raise ReportError(f"no run found under {sweep_dir} (no eval.csv)")
    runs = []
    for run_dir in run_dirs:
        try:
            runs.append(load_run(run_dir))
        except (OSError, KeyError, ValueError, TypeError, yaml.YAMLError) as err:  # ReportError too
            logger.warning("skipping %s: %s", run_dir, err)
    if not runs:
        raise ReportError(f"no readable run under {sweep_dir}")
    logger.info("loaded %d runs from %s", len(runs), sweep_dir)
    return runs


def tau_key(tau: float | None) -> float:
    """Sort key of a filter setting: no filter first, then tau ascending."""
    return -math.inf if tau is None else tau


def group(runs: Iterable[Run], key: Callable[[Run], Hashable]) -> dict[Hashable, list[Run]]:
    """Runs by ``key(run)``, in first-seen order."""
    groups: dict[Hashable, list[Run]] = {}
    for run in runs:
        groups.setdefault(key(run), []).append(run)
    return groups


def by_method(runs: Sequence[Run]) -> dict[str, list[Run]]:
    """Runs grouped by method label, ordered by (K, tau) as in the paper's tables."""
    groups = group(runs, lambda r: r.method)
    order = sorted(groups, key=lambda m: (groups[m][0].budget, tau_key(groups[m][0].tau), m))
    return {m: groups[m] for m in order}


def env_ids(runs: Sequence[Run]) -> list[str]:
    """Env ids found in the runs, in :data:`~mcb_maniskill.config.ENV_IDS` order (each task
    pair's training family before its unseen one), unknown ids last."""
    found = {env for run in runs for env in run.curves}
    rank = {env: i for i, env in enumerate(ENV_IDS)}
    return sorted(found, key=lambda e: (rank.get(e, len(rank)), e))


def curves_in(runs: Iterable[Run], env_id: str) -> list[Curve]:
    """The curves in ``env_id`` of those runs that were evaluated there."""
    return [r.curves[env_id] for r in runs if env_id in r.curves]


def by_method_and_env(runs: Sequence[Run]) -> Iterator[tuple[str, str, list[Run]]]:
    """``(method, env_id, runs of that method evaluated in env_id)``, methods in
    :func:`by_method` order and envs in :func:`env_ids` order, empty groups left out."""
    for method, same in by_method(runs).items():
        for env_id in env_ids(runs):
            evaluated = [r for r in same if env_id in r.curves]
            if evaluated:
                yield method, env_id, evaluated
