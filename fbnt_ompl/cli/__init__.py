"""The ``fbnt-ompl`` command line: :func:`fbnt_ompl.cli.main.main` and one module per group of commands."""
