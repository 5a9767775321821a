"""The ``fbnt-ompl`` command line: :func:`main` (:mod:`fbnt_ompl.cli.commands`), the shared arguments
(:mod:`fbnt_ompl.cli.args`) and the field's commands (:mod:`fbnt_ompl.cli.train`)."""

from fbnt_ompl.cli.commands import main

__all__ = ["main"]
