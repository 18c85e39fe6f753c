"""The scripts report bad input as one line, ``error: <message>``, with exit code 2.

One case per script runs as a subprocess (each fails before an env is built, but spends
seconds importing torch and ManiSkill, so they start together), export.py in-process; the
other library errors go through the same :func:`mcb_maniskill.cli.user_errors` in-process.
Only bad input is shortened: any other exception keeps its traceback.
"""

from __future__ import annotations

import os
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from mcb_maniskill.checkpoint import CHECKPOINT
from mcb_maniskill.cli import user_errors
from mcb_maniskill.config import TrainConfig
from mcb_maniskill.trainer import train

SCRIPTS = Path(__file__).parents[1] / "scripts"

CASES = {
    "unknown_method": ("train.py", ["method=nope"], "unknown method 'nope'"),
    "missing_checkpoint": ("eval.py", ["checkpoint={tmp}/missing.pt"], "checkpoint not found"),
    "missing_report_dir": ("report.py", ["{tmp}/no_sweep"], "does not exist"),
    "not_a_run_summary": ("relabel_runs.py", ["{tmp}", "--out", "{tmp}/o"], "not a run summary"),
}


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    """Each case's finished script, plus ``full_error``: the first case under
    ``HYDRA_FULL_ERROR=1``."""
    tmp = tmp_path_factory.mktemp("cli")
    jobs = {}
    for name, (script, args, _) in [*CASES.items(), ("full_error", CASES["unknown_method"])]:
        cmd = [sys.executable, str(SCRIPTS / script), *(a.format(tmp=tmp) for a in args)]
        if script not in ("report.py", "relabel_runs.py"):  # the Hydra scripts
            cmd.append(f"hydra.run.dir={tmp / name}")
        env = dict(os.environ, HYDRA_FULL_ERROR="1" if name == "full_error" else "0")
        jobs[name] = subprocess.Popen(
            cmd, cwd=tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    done = {}
    for name, job in jobs.items():
        out, err = job.communicate(timeout=300)
        done[name] = subprocess.CompletedProcess(job.args, job.returncode, out, err)
    return done


@pytest.mark.parametrize("name", CASES)
def test_bad_input_is_one_error_line_with_exit_code_2(results, name):
    proc = results[name]
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    (line,) = proc.stderr.splitlines()
    assert line.startswith("error: ") and CASES[name][2] in line


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"method": "custom", "collision_budget": 0}, "collision_budget must be >= 1, got 0"),
        ({}, "already holds a run; pass resume=true"),
    ],
)
def test_train_errors_become_one_line(tmp_path, capsys, overrides, message):
    (tmp_path / CHECKPOINT).write_bytes(b"")  # a run directory that already holds a run
    with pytest.raises(SystemExit) as exit_info, user_errors():
        train(TrainConfig(**overrides), tmp_path)
    assert exit_info.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("error: ") and message in line


@pytest.mark.parametrize(
    "args, message",
    [
        (["checkpoint={tmp}/missing.pt", "out={tmp}/p.onnx"], "error: checkpoint not found"),
        (["checkpoint={tmp}/missing.pt"], "error: out is required: pass out=..."),
    ],
)
def test_export_errors_become_one_line(tmp_path, monkeypatch, capsys, args, message):
    """scripts/export.py run in-process (Hydra and all) on a missing checkpoint, and without
    a required value."""
    export_main = runpy.run_path(str(SCRIPTS / "export.py"))["main"]
    monkeypatch.setenv("HYDRA_FULL_ERROR", "0")
    monkeypatch.setattr(sys, "argv", ["export.py", *(a.format(tmp=tmp_path) for a in args)])
    with pytest.raises(SystemExit) as exit_info:
        export_main()
    assert exit_info.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(message)


def test_other_value_errors_keep_their_traceback():
    """A failure inside a run (here the base's check of a diverged policy's action) is no
    bad input: it passes unchanged, traceback and all."""
    with pytest.raises(ValueError, match="action contains NaN"), user_errors():
        raise ValueError("action contains NaN or inf: tensor([nan, 0.])")


def test_hydra_full_error_shows_the_traceback(results):
    proc = results["full_error"]
    assert proc.returncode == 1
    assert "Traceback" in proc.stderr
    assert "UserError: unknown method 'nope'" in proc.stderr
