"""``python -m coopid``: the same command line as the ``coopid`` script."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
