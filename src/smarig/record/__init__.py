"""Run directories: writer (live, crash-safe) and reader (for analysis and plots)."""

from smarig.record.meta import RunMeta
from smarig.record.reader import RunData, read_run
from smarig.record.writer import RunWriter, frame_columns, new_run_dir

__all__ = ["RunData", "RunMeta", "RunWriter", "frame_columns", "new_run_dir", "read_run"]
