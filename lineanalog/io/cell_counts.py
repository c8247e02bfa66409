"""Tables of cells per segment (a hardware analogue's drawing: vessel, cells), read from CSV."""

from __future__ import annotations

import csv

from lineanalog.errors import InputFileError

__all__ = ["read_segment_table"]


def read_segment_table(path) -> dict:
    """A segment table: CSV with columns ``vessel`` and ``cells`` (one row per vessel) → {vessel: cells}."""
    from pathlib import Path

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputFileError(f"{path}: cannot read the segment table ({error})") from None
    rows = list(csv.DictReader(text.splitlines()))
    if not rows or not {"vessel", "cells"} <= set(rows[0]):
        raise InputFileError(f"{path}: a segment table needs a header with columns 'vessel' and 'cells'")
    table = {}
    for line, row in enumerate(rows, start=2):
        try:
            count = int(row["cells"])
        except (TypeError, ValueError):
            raise InputFileError(f"{path}, line {line}: vessel '{row['vessel']}': 'cells' must be a whole number "
                                 f"(got {row['cells']!r})") from None
        if count < 1:
            raise InputFileError(f"{path}, line {line}: vessel '{row['vessel']}': 'cells' must be at least 1")
        table[row["vessel"].strip()] = count
    return table
