"""Errors that reach the user as one line and an exit code (docs/pipeline.md#exit-codes-and-errors)."""


class HandeyeError(Exception):
    """Base of every error the CLI turns into one stderr line."""

    exit_code = 2


class InputError(HandeyeError):
    """Bad usage or invalid input: exit code 2."""

    exit_code = 2


class UnsolvableError(HandeyeError):
    """The data cannot give an answer (degenerate motion, nothing detected): exit 1."""

    exit_code = 1
