"""Error reporting shared by the command-line scripts (train.py, eval.py, report.py, export.py).

Bad input (a :class:`~mcb_maniskill.errors.UserError` from a config check, a checkpoint, a
run or report directory; a missing file; a run directory that already holds a run) is
reported as one line, ``error: <message>`` on stderr, with exit code 2.
``HYDRA_FULL_ERROR=1`` shows the traceback instead; any other exception, a plain
ValueError included, keeps its traceback.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Iterator

from hydra.core.hydra_config import HydraConfig
from hydra.errors import CompactHydraException
from hydra.types import RunMode

from .errors import UserError

log = logging.getLogger(__name__)

USER_ERRORS: tuple[type[Exception], ...] = (UserError, FileNotFoundError, FileExistsError)
"""The exception types by which the library reports bad input (``ReportError`` of
:mod:`mcb_maniskill.report` is a ``UserError``)."""

EXIT_USER_ERROR = 2


class SweepJobError(CompactHydraException):
    """A multirun job stopped by bad input. Hydra runs the other jobs, then prints the first
    failed job's message (without traceback) and exits with status 1."""


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Report :data:`USER_ERRORS` raised in the block as one line.

    In a single run: ``error: <message>`` on stderr and ``SystemExit(2)``. In a Hydra
    multirun the job logs that line (console and job log) and fails with a
    :class:`SweepJobError`, so that the remaining jobs still run. With
    ``HYDRA_FULL_ERROR=1`` the exception passes unchanged.
    """
    try:
        yield
    except USER_ERRORS as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        text = " ".join(str(err).splitlines())
        if HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN:
            log.error(text)
            raise SweepJobError(f"error: {text}") from err
        print(f"error: {text}", file=sys.stderr)
        raise SystemExit(EXIT_USER_ERROR) from None
