"""The exception type of bad input, kept apart so that every layer can import it."""

from __future__ import annotations


class UserError(ValueError):
    """Bad input: a config value, a checkpoint, a run directory or a report directory that
    does not fit. The scripts print its message as one line (:func:`mcb_maniskill.cli.user_errors`);
    other ValueErrors are failures and keep their traceback."""
