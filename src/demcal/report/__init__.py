"""The calibration report: one self-contained HTML page of a campaign folder (``build``),
its figures (``figures``, matplotlib), the page writer (``page``) and what it reads
(``data``: results.json, the run store, the stored piles, the bench measurements)."""

from demcal.report.build import build_report
from demcal.report.data import CampaignData, ReportError

__all__ = ["CampaignData", "ReportError", "build_report"]
