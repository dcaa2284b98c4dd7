"""The application: the main job, the report, the text summaries (imported only by the CLI)."""

from .report import write_report
from .job import run, summary_table

__all__ = ["run", "summary_table", "write_report"]
