"""``python -m cosim``: the same as the ``cosim`` command."""

import sys

from cosim.entry import main

sys.exit(main())
