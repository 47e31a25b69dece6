"""``python -m conebot …`` runs the command line, the same as the ``conebot`` script."""

import sys

from conebot.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
