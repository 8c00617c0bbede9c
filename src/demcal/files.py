"""Files read with a size cap and written whole or not at all; output paths checked before
any work.

Every reader goes through ``read_bytes``: a missing file, a folder, a device such as
``/dev/zero`` or a file larger than the cap meets a ``ConfigError`` naming the path and the
reason, before a byte is parsed. Every command checks its output paths with
``check_output_file`` / ``check_output_folder`` before it simulates: a result is never lost
because the place it goes to was wrong.
"""

from __future__ import annotations

import os
import stat
import tempfile
import threading
from pathlib import Path

from demcal.errors import ConfigError

# Caps far above any real input (the paper's whole campaign config is 3 kB, a results.json
# under 1 MB, a phone photo under 20 MB) and far below what would exhaust memory.
TEXT_LIMIT = 64 * 2**20
PHOTO_LIMIT = 256 * 2**20


def _size(n: int) -> str:
    return f"{n / 2**20:.0f} MiB" if n >= 2**20 else f"{n} bytes"


def check_input_file(path: str | Path, what: str = "a file", limit: int = TEXT_LIMIT) -> Path:
    """``path`` if it is a regular file of at most ``limit`` bytes, else ``ConfigError``."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{path}: is a folder, expected {what}")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{path}: not a regular file (a device, pipe or socket), "
                          f"expected {what}")
    if st.st_size > limit:
        raise ConfigError(f"{path}: {_size(st.st_size)}, more than the {_size(limit)} "
                          f"allowed for {what}")
    return path


def read_bytes(path: str | Path, what: str = "a file", limit: int = TEXT_LIMIT) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes."""
    path = check_input_file(path, what, limit)
    try:
        with path.open("rb") as fh:
            data = fh.read(limit + 1)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    if len(data) > limit:  # grew since it was checked
        raise ConfigError(f"{path}: more than the {_size(limit)} allowed for {what}")
    return data


def read_text(path: str | Path, what: str = "a text file", limit: int = TEXT_LIMIT) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes."""
    data = read_bytes(path, what, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not UTF-8 text (byte {err.start}), expected "
                          f"{what}") from None


def _probe(folder: Path, option: str, path: Path) -> None:
    """Create and remove a file in ``folder``: the only test of writability that holds for
    root, read-only mounts and pseudo file systems alike."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".demcal-probe-")
    except OSError as err:
        raise ConfigError(f"{option} {path}: cannot write in {folder} "
                          f"({err.strerror})") from None
    os.close(fd)
    os.unlink(name)


def check_output_file(path: str | Path, option: str) -> Path:
    """``path`` if a file can be written there: not a folder, in an existing, writable
    folder. ``option`` names where the path came from (``--out``) in the message."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is a folder, expected a file name")
    parent = path.absolute().parent
    if not parent.exists():
        raise ConfigError(f"{option} {path}: folder does not exist: {parent}")
    if not parent.is_dir():
        raise ConfigError(f"{option} {path}: {parent} is not a folder")
    _probe(parent, option, path)
    return path


def check_figure_format(path: str | Path, option: str) -> Path:
    """``path`` if its suffix is a format matplotlib writes (png, pdf, svg, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(path)
    allowed = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in allowed:
        raise ConfigError(f"{option} {path}: "
                          + (f"unknown figure format {suffix!r}" if suffix else "no suffix")
                          + f"; allowed: {', '.join(allowed)}")
    return path


def check_output_folder(path: str | Path, option: str) -> Path:
    """``path`` if it is, or can be made, a writable folder (missing parents are made when
    it is written)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a folder")
    existing = path.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{option} {path}: {existing} is not a folder")
    _probe(existing, option, path)
    return path


def write_atomic(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file beside it, named after
    this process and thread, renamed over ``path``: a reader never sees half a file, two
    writers of the same file (two campaigns on one folder) each replace it whole, and the
    file gets the permissions of a plain write."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
