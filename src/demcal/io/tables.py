"""Reading data files: TOML, long-form CSV (``section,field,value`` rows) and wide CSV
(a column per quantity, a row per run)."""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from demcal.errors import ConfigError
from demcal.files import read_text

CSV_COLUMNS = ("section", "field", "value")


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing, oversized or malformed file raises ``ConfigError``."""
    text = read_text(path, "a TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None


MAX_COLUMNS = 256  # of a wide table of runs: far beyond any design's factors and responses


def _csv_lines(path: Path) -> list[tuple[int, str]]:
    """The (line number, text) of a CSV file's lines, blank and ``#`` lines left out."""
    text = read_text(path, "a CSV text file")
    if "\0" in text:
        raise ConfigError(f"{path}: has NUL bytes, expected a CSV text file")
    return [(n, line) for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]


def _finite(cell: str) -> float:
    value = float(cell)
    if not math.isfinite(value):
        raise ValueError(cell)
    return value


def read_long_csv(path: str | Path, text_fields: frozenset[str] = frozenset()) -> dict[str, Any]:
    """Parse a long-form CSV into ``{section: {field: [values...]}}``.

    Each row is one value; repeated (section, field) rows append in file order. Values are
    numbers, except in ``text_fields`` (kept as the string of their first row). Blank lines
    and lines starting with ``#`` are skipped.
    """
    path = Path(path)
    lines = _csv_lines(path)
    if not lines:
        raise ConfigError(f"{path}: empty CSV file, expected the header {','.join(CSV_COLUMNS)}")
    rows = list(csv.reader(line for _, line in lines))
    header = tuple(cell.strip() for cell in rows[0])
    if header != CSV_COLUMNS:
        raise ConfigError(f"{path}: line {lines[0][0]}: header {','.join(header)!r} must be "
                          f"{','.join(CSV_COLUMNS)!r}")
    out: dict[str, Any] = {}
    for (lineno, _), row in zip(lines[1:], rows[1:], strict=True):
        if len(row) != 3:
            raise ConfigError(f"{path}: line {lineno}: expected 3 cells (section,field,value), "
                              f"got {len(row)}")
        section, field, cell = (c.strip() for c in row)
        table = out.setdefault(section, {})
        if field in text_fields:
            table.setdefault(field, cell)
            continue
        try:
            value = _finite(cell)
        except ValueError:
            raise ConfigError(f"{path}: line {lineno}: {section}.{field} = {cell!r}: "
                              "not a finite number") from None
        table.setdefault(field, []).append(value)
    return out


def read_csv_columns(path: str | Path, text: frozenset[str] | set[str] = frozenset()
                     ) -> dict[str, np.ndarray]:
    """Parse a wide CSV (a header row, then one row per run) into numeric columns, and the
    columns named in ``text`` as strings (labels such as blocks); a non-numeric or missing
    cell raises ``ConfigError`` naming its line and column."""
    path = Path(path)
    lines = _csv_lines(path)
    if len(lines) < 2:
        raise ConfigError(f"{path}: need a header row and at least one data row")
    header = [cell.strip() for cell in next(csv.reader([lines[0][1]]))]
    if len(header) > MAX_COLUMNS:  # said before the rows are parsed
        raise ConfigError(f"{path}: line {lines[0][0]}: {len(header)} columns; a table of "
                          f"runs has at most {MAX_COLUMNS} (factors, responses, labels)")
    rows = list(csv.reader(line for _, line in lines))
    if len(set(header)) != len(header) or "" in header:
        raise ConfigError(f"{path}: line {lines[0][0]}: column names {header} must be "
                          "distinct and non-empty")
    values = np.empty((len(rows) - 1, len(header)))
    labels: dict[str, list[str]] = {name: [] for name in header if name in text}
    for r, ((lineno, _), row) in enumerate(zip(lines[1:], rows[1:], strict=True)):
        if len(row) != len(header):
            raise ConfigError(f"{path}: line {lineno}: {len(row)} cells for {len(header)} "
                              "columns")
        for c, cell in enumerate(row):
            if header[c] in labels:
                if not cell.strip():
                    raise ConfigError(f"{path}: line {lineno}, column {header[c]!r}: empty "
                                      "label")
                labels[header[c]].append(cell.strip())
                continue
            try:
                values[r, c] = _finite(cell)
            except ValueError:
                raise ConfigError(f"{path}: line {lineno}, column {header[c]!r}: "
                                  f"{cell.strip()!r} is not a finite number") from None
    return {name: np.array(labels[name]) if name in labels else values[:, c]
            for c, name in enumerate(header)}


def write_pile_csv(path: str | Path, position, radius) -> None:
    """Final particle positions and radii in mm, one row per sphere (readable back with
    ``read_csv_columns``)."""
    pos = np.asarray(position, dtype=float).reshape(-1, 3) * 1e3
    rad = np.asarray(radius, dtype=float).reshape(-1) * 1e3
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["x_mm", "y_mm", "z_mm", "radius_mm"])
        out.writerows([repr(float(v)) for v in row] for row in np.column_stack([pos, rad]))
