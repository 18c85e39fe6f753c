"""Conditions: the runs of a directory tree grouped by the setting they were trained under.

A condition is every config field that is not the method (method, K, tau), the seed, the
run length or logging (:data:`~.runs.METHOD_FIELDS`,
:data:`~mcb_maniskill.config.LENGTH_AND_LOGGING_FIELDS`): the task pair (``env_id``), the
contact model and anything else that changes what a run learns from.

Sharing rule: a K = 1 run (SCR) ends its episode at the first collision, so the contact model
cannot act on it. A K = 1 run therefore also belongs to every condition that differs from its
own only in ``contact_model``, unless that condition has its own K = 1 run of the same method
and seed (then that one is used, and nothing is counted twice).
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from ..config import TrainConfig, flat_fields
from .runs import ReportError, Run, group, read_runs

logger = logging.getLogger(__name__)

CONTACT_FIELD = "contact_model"
NAMED_FIELDS = ("env_id", CONTACT_FIELD)
"""Fields that every condition name shows; any other field shows only where conditions differ."""
IMPLIED_FIELDS = frozenset({"eval_env_ids"})
"""Fields that the named ones already determine (a run is evaluated on its own task pair)."""


@dataclass(frozen=True)
class Condition:
    """The runs of one training setting, K = 1 runs shared from other contact models included."""

    name: str
    setting: dict[str, Any]  # condition field -> value
    runs: tuple[Run, ...]
    shared: tuple[Run, ...]  # the K = 1 runs taken from another contact model

    @property
    def train_env(self) -> str:
        """The training family's env id (the other evaluated env ids are unseen families)."""
        return str(self.setting["env_id"])

    def family(self, env_id: str) -> str:
        return "training" if env_id == self.train_env else "unseen"


def _without_contact(setting: tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
    return tuple(item for item in setting if item[0] != CONTACT_FIELD)


def _check_unique(runs: Sequence[Run], name: str) -> None:
    for (method, seed), same in group(runs, lambda r: (r.method, r.seed)).items():
        if len(same) > 1:
            paths = ", ".join(str(r.path) for r in same)
            raise ReportError(f"{method} seed {seed} is more than one run in {name} ({paths})")


def _names(settings: Sequence[dict[str, Any]]) -> list[str]:
    """Directory-safe names: the :data:`NAMED_FIELDS` values, then ``key=value`` of any other
    field that differs between the settings, where it is not the :class:`TrainConfig` default
    (so that adding, say, a ``robot=go2`` condition leaves the other conditions' names as
    they were)."""
    differ = [k for k in _differing(settings) if k not in {*NAMED_FIELDS, *IMPLIED_FIELDS}]
    default = flat_fields(OmegaConf.structured(TrainConfig))
    names = []
    for s in settings:
        parts = [_text(s.get(k)) for k in NAMED_FIELDS]
        parts += [f"{k}={_text(s.get(k))}" for k in differ if s.get(k) != default.get(k)]
        names.append(re.sub(r"[^A-Za-z0-9._=+-]", "_", "_".join(parts)))
    return names


def _differing(settings: Sequence[dict[str, Any]]) -> list[str]:
    """The fields whose values are not the same in every setting (a missing field is null)."""
    keys = sorted({k for s in settings for k in s})
    return [k for k in keys if len({json.dumps(s.get(k)) for s in settings}) > 1]


def _text(value: Any) -> str:
    if isinstance(value, list):
        return "+".join(map(str, value))
    return "unset" if value is None else str(value)


def group_conditions(runs: Sequence[Run]) -> list[Condition]:
    """The runs' conditions, sorted by name, with the K = 1 sharing rule applied.

    Raises :class:`ReportError` when a method and seed is more than one run of a condition."""
    by_setting = group(runs, lambda r: r.setting)
    settings = sorted(by_setting)
    decoded = [{k: json.loads(v) for k, v in s} for s in settings]
    conditions = []
    for setting, values, name in zip(settings, decoded, _names(decoded), strict=True):
        own = by_setting[setting]
        have = {(r.method, r.seed) for r in own if r.budget == 1}
        shared = tuple(
            r
            for r in runs
            if r.budget == 1
            and r.setting != setting
            and _without_contact(r.setting) == _without_contact(setting)
            and (r.method, r.seed) not in have
        )
        members = (*own, *shared)
        _check_unique(members, name)
        conditions.append(Condition(name, values, members, shared))
    conditions.sort(key=lambda c: c.name)
    if shared_count := sum(len(c.shared) for c in conditions):
        logger.info("%d K = 1 runs shared across contact models", shared_count)
    return conditions


def _differences(conditions: Sequence[Condition]) -> str:
    settings = [c.setting for c in conditions]
    return "; ".join(
        f"{k}: {', '.join(sorted({json.dumps(s.get(k)) for s in settings}))}"
        for k in _differing(settings)
    )


def single_condition(runs: Sequence[Run]) -> Condition:
    """The one condition of ``runs``; raises :class:`ReportError` if they span several."""
    conditions = group_conditions(runs)
    if len(conditions) > 1:
        raise ReportError(
            f"the runs were trained with different settings ({_differences(conditions)}); "
            "report them by condition (report_sweep) or from a directory per setting"
        )
    return conditions[0]


def load_conditions(sweep_dir: Path) -> list[Condition]:
    """Every readable run below ``sweep_dir``, grouped into conditions."""
    return group_conditions(read_runs(sweep_dir))


def load_runs(sweep_dir: Path) -> list[Run]:
    """The runs below ``sweep_dir``, which must form one condition with each method and seed
    once, so that no mean mixes training settings or counts a run twice."""
    return list(single_condition(read_runs(sweep_dir)).runs)
