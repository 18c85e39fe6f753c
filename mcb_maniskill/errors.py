"""The exception type of bad input and the check of an output directory, kept apart so
that every layer can import them."""

from __future__ import annotations

from pathlib import Path


class UserError(ValueError):
    """Bad input: a config value, a checkpoint, a run directory or a report directory that
    does not fit. The scripts print its message as one line (:func:`mcb_maniskill.cli.user_errors`);
    other ValueErrors are failures and keep their traceback."""


def writable_dir(path: Path) -> Path:
    """Create ``path`` if needed and make sure files can be written there."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise UserError(f"output directory {path} is not writable: {err}") from err
    return path
