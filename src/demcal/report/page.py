"""One self-contained HTML page: figures embedded as PNG data (and written as PNG and SVG
files beside it), tables inline (and written as CSV), no scripts, no network."""

from __future__ import annotations

import base64
import csv
import html
from pathlib import Path

from matplotlib.figure import Figure

from demcal.files import write_atomic

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; color: #222;
       line-height: 1.45; padding: 0 1em; }
h1 { border-bottom: 2px solid #1f4e79; padding-bottom: .2em; }
h2 { color: #1f4e79; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #eef3f8; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0; } figcaption { font-size: .88em; color: #555; }
img { max-width: 100%; }
.note { background: #fff8e1; border-left: 4px solid #f0ad4e; padding: .4em .8em; }
.pending { background: #f4f4f4; border-left: 4px solid #999; padding: .4em .8em; }
.warning { background: #fff4e0; border-left: 4px solid #d98200; padding: .4em .8em; }
code { background: #f4f4f4; padding: 0 .2em; }
"""


def fmt(v, digits: int = 4) -> str:
    """A table cell: numbers to ``digits`` significant digits, None as a dash."""
    if v is None:
        return "–"
    if isinstance(v, bool) or not isinstance(v, int | float):
        return str(v)
    if isinstance(v, int):
        return f"{v:,}"
    return f"{v:.{digits}g}" if abs(v) < 1e5 else f"{v:.4e}"


class Page:
    """Sections of a report page, written into ``out`` with figures in ``out/figures`` and
    tables in ``out/tables``."""

    def __init__(self, out: Path, title: str):
        self.out = Path(out)
        self.title = title
        self.parts: list[str] = []
        self.figures: list[Path] = []
        (self.out / "figures").mkdir(parents=True, exist_ok=True)
        (self.out / "tables").mkdir(parents=True, exist_ok=True)

    def heading(self, text: str, anchor: str) -> None:
        self.parts.append(f'<h2 id="{anchor}">{html.escape(text)}</h2>')

    def text(self, text: str, cls: str | None = None) -> None:
        """A paragraph (already HTML: callers escape what came from data)."""
        attr = f' class="{cls}"' if cls else ""
        self.parts.append(f"<p{attr}>{text}</p>")

    def table(self, name: str | None, header: list[str], rows: list[list]) -> None:
        """An HTML table; with ``name``, also ``tables/<name>.csv`` (full precision)."""
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in row)
                       + "</tr>" for row in rows)
        self.parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        if name:
            with open(self.out / "tables" / f"{name}.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(header)
                w.writerows(rows)

    def figure(self, name: str, fig: Figure, caption: str) -> None:
        """Embed ``fig`` as PNG data; write figures/<name>.png and .svg."""
        png = self.out / "figures" / f"{name}.png"
        fig.savefig(png, dpi=110)
        fig.savefig(self.out / "figures" / f"{name}.svg")
        data = base64.b64encode(png.read_bytes()).decode()
        self.figures.append(png)
        self.parts.append(f'<figure><img alt="{html.escape(caption)}" '
                          f'src="data:image/png;base64,{data}"><figcaption>'
                          f'{html.escape(caption)} (<a href="figures/{name}.svg">SVG</a>)'
                          "</figcaption></figure>")

    def write(self, path: Path) -> Path:
        doc = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
               f"<title>{html.escape(self.title)}</title><style>{CSS}</style></head><body>"
               f"<h1>{html.escape(self.title)}</h1>\n" + "\n".join(self.parts)
               + "\n</body></html>\n")
        return write_atomic(path, doc)
