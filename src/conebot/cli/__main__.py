"""``python -m conebot.cli …`` runs the command line."""

import sys

from conebot.cli.main import main

sys.exit(main())
