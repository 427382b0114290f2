"""``python -m learn.cli``: the ``learn`` command (``learn experiment`` starts its runs this way)."""

import sys

from learn.cli import main

sys.exit(main())
