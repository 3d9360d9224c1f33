"""The one file-reading layer of Parapose: every file kind reads through it.

- :mod:`parapose.files.units` — the units a file writes in a key or a column header (``_mm``,
  ``_deg``, ``_ms`` …) and their exact conversions to and from SI;
- :mod:`parapose.files.tables` — TOML documents: reading the text, syntax errors with line and
  column, tables read key by key with units, ranges, stable codes, did-you-mean and the key's
  location in every message;
- :mod:`parapose.files.csv` — CSV files with the unit in every header cell: comment lines, cells
  that must be finite numbers, refusals naming the line.

The domain readers (robot files ``config.py``, scenarios ``scenario.py``, controller files
``controller_file.py``, run files ``run/file.py``, actuator models ``actuator_models.py``, pose and
angle CSV ``posecsv.py``, experiments ``identify/experiment.py``, calibration data
``calibrate/data.py``) build on these modules; the errors are those of :mod:`parapose.errors`.
"""
