"""``python -m fbnt_ompl.cli``: the command line."""

import sys

from fbnt_ompl.cli.main import main

sys.exit(main())
