"""``python -m fbnt_ompl.cli``: the command line."""

import sys

from fbnt_ompl.cli.commands import main

sys.exit(main())
