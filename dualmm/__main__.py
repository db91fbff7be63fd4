"""``python -m dualmm``: the ``dualmm`` command (:func:`dualmm.cli.main`)."""

import sys

from .cli import main

sys.exit(main())
