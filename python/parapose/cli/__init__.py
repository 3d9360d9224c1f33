"""The ``parapose`` command line (entry point :func:`parapose.cli.main.main`).

One module per concept: :mod:`.common` (parser, robot resolver, units, output), one ``*_cmd``
module per command (``robot``, ``ik``/``fk``, ``workspace``, ``check``, ``demo``) and :mod:`.main`.
"""

from .main import main

__all__ = ["main"]
