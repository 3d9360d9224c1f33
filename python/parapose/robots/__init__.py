"""Built-in robot descriptions (package data): one ``<preset>.toml`` file per preset.

Load them with :func:`parapose.config.load_preset`; list them with :func:`parapose.config.preset_names`.
"""
