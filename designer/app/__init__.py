"""The application: the one generate sequence, the main job, the report, the text summaries."""

from .generate import Generation, generate
from .job import run, summary_table
from .report import write_report

__all__ = ["Generation", "generate", "run", "summary_table", "write_report"]
