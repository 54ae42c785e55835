"""Records streamed to a Parquet file as the chunks of a study finish: :class:`ParquetSink`.

For maps and tolerance studies too large to hold: each chunk's flat records (one
dict per map point or motor) are appended as a row group, so memory holds one chunk.
The file is written beside its target and renamed into place when complete
(:mod:`pad_design.io`'s rule: nothing on disk is replaced by a partial file); read it
with ``pandas.read_parquet``. Needs pyarrow (the ``distributed`` extra).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from pad_design.errors import InputError

__all__ = ["ParquetSink"]


class ParquetSink:
    """Append records (lists of flat dicts with the same keys) to a Parquet file.

    Use as a context manager: the file appears at ``path`` when the block ends
    without an exception, and not at all otherwise.

    Parameters
    ----------
    path
        The ``.parquet`` file to write.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError(
                "Parquet output needs pyarrow: pip install 'pad-design[distributed]'"
            ) from None
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise InputError(f"{self.path}: the directory {self.path.parent} does not exist")
        self._writer = None
        self._tmp: str | None = None
        self.rows = 0

    def __enter__(self) -> ParquetSink:
        fd, self._tmp = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent
        )
        os.close(fd)
        return self

    def write(self, records: list[dict[str, Any]]) -> None:
        """Append one chunk's records as a row group."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not records:
            return
        table = pa.Table.from_pylist(records)
        if self._writer is None:
            self._writer = pq.ParquetWriter(self._tmp, table.schema)
        self._writer.write_table(table.cast(self._writer.schema))
        self.rows += len(records)

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if self._writer is not None:
                self._writer.close()
            if exc_type is None:
                if self._writer is None:  # no record at all: an empty file with no columns
                    import pyarrow as pa
                    import pyarrow.parquet as pq

                    pq.write_table(pa.table({}), self._tmp)
                os.replace(self._tmp, self.path)
                self._tmp = None
        finally:
            if self._tmp is not None and os.path.exists(self._tmp):
                os.unlink(self._tmp)
