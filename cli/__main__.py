"""``python -m cli``: the ``screw-rover`` command line."""

import sys

from cli import main

sys.exit(main())
