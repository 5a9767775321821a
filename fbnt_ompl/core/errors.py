"""Errors the CLI reports as a one-line message with exit code 2."""


class InputError(ValueError):
    """Bad user input: a missing or malformed file, a value out of range, a point in collision."""


class WorkerFailed(RuntimeError):
    """A worker of a data-parallel training died or failed: the CLI reports it in one line (exit code 1), and nothing
    is written."""
