"""Evaluation metrics are rounded in the log line and on the progress bar only."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import torch

from mcb_maniskill.config import TrainConfig
from mcb_maniskill.evaluation import EvalMetrics
from mcb_maniskill.trainer import _evaluate

METRICS = {
    "MCBNav-v0": EvalMetrics(sr=0.6, av=0.16093590689683765, ael=122.56666666666666, ans=-0.35),
    "MCBNavUnseen-v0": EvalMetrics(sr=1 / 3, av=0.2, ael=40.0, ans=0.6123456),
}


def test_metrics_print_with_their_own_decimals():
    assert str(METRICS["MCBNav-v0"]) == "sr=0.60 av=0.161 ael=122.6 ans=-0.350"
    assert METRICS["MCBNavUnseen-v0"].formatted() == {
        "sr": "0.33",
        "av": "0.200",
        "ael": "40.0",
        "ans": "0.612",
    }


def test_evaluation_logs_rounded_and_returns_full_precision(caplog, tmp_path):
    evaluator = SimpleNamespace(evaluate=lambda *args: METRICS)
    scalars, postfix = [], {}
    writer = SimpleNamespace(add_scalar=lambda *args: scalars.append(args))
    bar = SimpleNamespace(set_postfix=lambda fields, refresh: None)
    cpu = torch.device("cpu")
    with caplog.at_level(logging.INFO, logger="mcb_maniskill.trainer"):
        rows = _evaluate(TrainConfig(), evaluator, None, cpu, 2500, tmp_path, writer, bar, postfix)
    assert caplog.messages == [
        "step 2500: MCBNav-v0 sr=0.60 av=0.161 ael=122.6 ans=-0.350; "
        "MCBNavUnseen-v0 sr=0.33 av=0.200 ael=40.0 ans=0.612"
    ]
    assert postfix == {"sr": "0.60"}
    assert rows[0] == {"step": 2500, "env_id": "MCBNav-v0", **METRICS["MCBNav-v0"].as_dict()}
    assert ("eval/MCBNavUnseen-v0/sr", 1 / 3, 2500) in scalars
