"""``python -m dynnet``: the ``dynnet`` command (see :mod:`dynnet.cli`)."""

import sys

from dynnet.cli import main

if __name__ == "__main__":
    sys.exit(main())
