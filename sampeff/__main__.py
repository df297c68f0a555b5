"""``python -m sampeff``: the same as the ``sampeff`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
