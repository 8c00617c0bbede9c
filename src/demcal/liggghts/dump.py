"""LIGGGHTS ``dump custom`` text files: each frame as arrays by column name."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from demcal.errors import DemcalError


class DumpError(DemcalError):
    """A dump file that is not LIGGGHTS' custom text format."""


def read_dump(path: str | Path) -> list[dict[str, np.ndarray]]:
    """Frames of ``path``: {"step": int, column: array (atoms,)}, rows in file order."""
    path = Path(path)
    lines = path.read_text().splitlines()
    frames, k = [], 0
    try:
        while k < len(lines):
            if not lines[k].startswith("ITEM: TIMESTEP"):
                raise DumpError(f"{path}: line {k + 1}: expected 'ITEM: TIMESTEP', got "
                                f"{lines[k][:40]!r}")
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            header = lines[k + 8]
            if not header.startswith("ITEM: ATOMS"):
                raise DumpError(f"{path}: line {k + 9}: expected 'ITEM: ATOMS …'")
            names = header.split()[2:]
            rows = lines[k + 9:k + 9 + n]
            table = (np.array([r.split() for r in rows], dtype=float).reshape(n, len(names))
                     if n else np.zeros((0, len(names))))
            frame = {"step": step, **{c: table[:, j] for j, c in enumerate(names)}}
            frames.append(frame)
            k += 9 + n
    except (IndexError, ValueError) as err:
        raise DumpError(f"{path}: truncated or malformed near line {k + 1} ({err})") from None
    return frames
