"""Self-contained HTML reports assembled from the stages' own results and figures."""

from gaitlab.report.html import build_report

__all__ = ["build_report"]
