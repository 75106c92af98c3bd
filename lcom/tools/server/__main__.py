"""``python -m lcom.tools.server`` (and ``python -m lcom.server``): :func:`lcom.tools.server.cli.main`."""

import sys

from lcom.tools.server.cli import main

if __name__ == "__main__":
    sys.exit(main())
