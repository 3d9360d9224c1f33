"""``python -m parapose``: the ``parapose`` command line."""

from __future__ import annotations

import sys

from parapose.cli.main import main

sys.exit(main())
