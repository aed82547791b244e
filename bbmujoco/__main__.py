"""``python -m bbmujoco``: the command line."""

import sys

from bbmujoco.cli import main

sys.exit(main())
