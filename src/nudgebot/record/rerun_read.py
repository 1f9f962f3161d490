"""A ``.rrd`` recording read back with Rerun's SDK: each entity's columns over sim time (tests, plots)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from nudgebot.errors import NudgebotError
from nudgebot.record.rerun_log import TIMELINE, rerun_module


def recorded_columns(path: str | Path) -> dict[str, dict[str, list]]:
    """``{entity path: {column: values}}``, rows in the order logged; ``"sim_time"`` in s (absent for
    static data). Component columns are named as Rerun names them (e.g. ``"Scalars:scalars"``)."""
    rerun_module()
    from rerun.chunk import RrdReader

    if not Path(path).is_file():
        raise NudgebotError(f"recording {str(path)!r} not found")
    columns: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in RrdReader(str(path)).store().stream().to_chunks():
        batch = chunk.to_record_batch()
        entity = str(chunk.entity_path)
        for name in batch.schema.names:
            if name == "rerun.controls.RowId" or name == "log_time":
                continue
            column = batch.column(name)
            if name == TIMELINE:
                columns[entity][name].extend(v / 1e9 for v in column.cast("int64").to_pylist())
            else:
                columns[entity][name].extend(column.to_pylist())
    return {entity: dict(cols) for entity, cols in columns.items()}
