"""Errors the CLI reports as a one-line message with exit code 2."""


class InputError(ValueError):
    """Bad user input: a missing or malformed file, a value out of range, a point in collision."""
