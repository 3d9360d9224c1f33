"""Self-contained HTML reports: one page per run, per simulation folder and per calibration, and the
demo's index (docs/reports.md).

A page is built from sections of text, facts, tables, figures (inline PNG) and preformatted settings,
and written as one HTML file with no network resource (:class:`ReportPage`, :func:`write_index`).
Values are escaped by Jinja2's autoescaping; the figures are matplotlib figures or PNG files.
"""

from .page import Figure, ReportPage, Section, Table
from .tables import metric_comparison_table, metrics_table

__all__ = ["Figure", "ReportPage", "Section", "Table", "metric_comparison_table", "metrics_table"]
