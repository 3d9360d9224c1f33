"""Built-in robot descriptions (package data): one ``<preset>.toml`` file per preset.

Load them with :func:`parapose.robot.robot_file.load_preset`; list them with
:func:`parapose.robot.robot_file.preset_names`.
"""
