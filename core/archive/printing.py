"""A query's rows on the terminal: an aligned table, CSV or JSON lines."""

import csv
import json
import sys
from datetime import date, datetime


def _plain(value: object) -> object:
    if isinstance(value, datetime | date):
        return value.isoformat()
    if isinstance(value, float):
        return round(value, 6)
    return value


def print_rows(columns: list[str], rows: list[tuple], form: str = "table") -> None:
    """Print query rows to standard output as an aligned table, CSV (`form="csv"`) or one JSON object a line
    (`form="json"`)."""
    if form == "json":
        for row in rows:
            print(json.dumps({c: _plain(v) for c, v in zip(columns, row, strict=True)}, default=str))
        return
    if form == "csv":
        writer = csv.writer(sys.stdout)
        writer.writerow(columns)
        writer.writerows([[_plain(v) for v in row] for row in rows])
        return
    cells = [[str(_plain(v)) for v in row] for row in rows]
    widths = [max([len(c), *(len(r[k]) for r in cells)]) for k, c in enumerate(columns)]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True)))
    for line in cells:
        print("  ".join(v.ljust(w) for v, w in zip(line, widths, strict=True)))
    print(f"({len(rows)} rows)")
