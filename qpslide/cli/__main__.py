"""``python3 -m qpslide.cli``: the ``qpslide`` command (:func:`~qpslide.cli.main`)."""

import sys

from qpslide.cli.command import main

sys.exit(main())
