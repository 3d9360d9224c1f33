"""Built-in simulation scenarios (package data): one ``<preset>.toml`` file per preset.

Load them with :meth:`parapose.Scenario.preset`; list them with :func:`parapose.list_scenarios`. The
format is documented in ``docs/scenario-file.md``.
"""
