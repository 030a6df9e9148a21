"""Building blocks of a self-contained HTML page: escaped text, sortable tables, figures
embedded as base64 PNG, one small inline script (no network, no external files).

Tables carry each cell's number in ``data-value`` (full precision, SI units) so that sorting is
numeric and a reader (or a test) can take the numbers back without parsing the shown text.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Iterable, Sequence

STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1b1b1b;
background:#fafafa;line-height:1.4}
header{background:#22364a;color:#fff;padding:18px 28px}
header h1{margin:0 0 4px 0;font-size:1.5em}header p{margin:2px 0;opacity:.9}
main{padding:12px 28px 40px 28px;max-width:1500px}
h2{border-bottom:2px solid #22364a;padding-bottom:3px;margin-top:34px}
h3{margin-top:22px}
table{border-collapse:collapse;margin:8px 0 14px 0;font-size:.9em;background:#fff}
th,td{border:1px solid #ccd;padding:3px 8px;text-align:right;white-space:nowrap}
th{background:#e8edf3;cursor:pointer;user-select:none}
th.sorted-asc::after{content:" \\25B2"}th.sorted-desc::after{content:" \\25BC"}
td.text,th.text{text-align:left}
.warn{background:#fff4e5;border-left:5px solid #e08a00;padding:6px 12px;margin:4px 0}
.ok{background:#eaf6ea;border-left:5px solid #2f8a2f;padding:6px 12px;margin:4px 0}
figure{display:inline-block;margin:8px 12px 8px 0;vertical-align:top;background:#fff;
border:1px solid #ddd;padding:6px}
figure img{max-width:100%;height:auto;display:block}
figcaption{font-size:.85em;color:#444;max-width:900px}
.summary-cards{display:flex;flex-wrap:wrap;gap:12px;margin:14px 0}
.card{background:#fff;border:1px solid #ccd;border-radius:6px;padding:10px 14px;min-width:180px}
.card b{font-size:1.3em;display:block}
details{margin:8px 0}summary{cursor:pointer;font-weight:600}
"""

SORT_SCRIPT = """
document.querySelectorAll('table.sortable').forEach(function(table){
  table.querySelectorAll('th').forEach(function(th, col){
    th.addEventListener('click', function(){
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      var asc = !th.classList.contains('sorted-asc');
      table.querySelectorAll('th').forEach(function(h){
        h.classList.remove('sorted-asc', 'sorted-desc');});
      th.classList.add(asc ? 'sorted-asc' : 'sorted-desc');
      function key(row){
        var cell = row.cells[col];
        var v = cell.getAttribute('data-value');
        if (v !== null && v !== '' && !isNaN(Number(v))) return Number(v);
        return cell.textContent.trim().toLowerCase();
      }
      rows.sort(function(a, b){
        var x = key(a), y = key(b);
        if (typeof x === 'number' && typeof y === 'number') return asc ? x - y : y - x;
        x = String(x); y = String(y);
        return asc ? x.localeCompare(y) : y.localeCompare(x);
      });
      rows.forEach(function(r){ body.appendChild(r); });
    });
  });
});
"""


def esc(text) -> str:
    return html.escape(str(text), quote=True)


def fmt(value, digits: int = 4) -> str:
    """A number for display (``n/a`` for None / NaN); other values as text."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        if not math.isfinite(float(value)):
            return "n/a"
        return f"{value:.{digits}g}"
    return str(value)


def with_error(value, err, digits: int = 4) -> str:
    shown = fmt(value, digits)
    if value is not None and err is not None and isinstance(err, (int, float)) \
            and math.isfinite(float(err)):
        shown += f" &plusmn; {err:.2g}"
    return shown


class Cell:
    """One table cell: shown HTML, and the number it stands for (``data-value``)."""

    def __init__(self, shown, value=None, text: bool | None = None):
        self.shown = shown
        self.value = value
        self.text = (value is None) if text is None else text

    def render(self) -> str:
        attrs = ' class="text"' if self.text else ""
        v = self.value
        if isinstance(v, bool):
            v = int(v)
        if isinstance(v, (int, float)) and math.isfinite(float(v)):
            attrs += f' data-value="{float(v)!r}"'
        return f"<td{attrs}>{self.shown}</td>"


def cell(value, err=None, digits: int = 4) -> Cell:
    """A numeric cell (with its standard error shown beside it), or a text cell."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return Cell(with_error(value, err, digits), value, text=False)
    return Cell(esc(fmt(value)), None, text=True)


def table(headers: Sequence[str], rows: Iterable[Sequence[Cell]], *, table_id: str = "",
          caption: str = "", sortable: bool = True) -> str:
    cls = ' class="sortable"' if sortable else ""
    ident = f' id="{esc(table_id)}"' if table_id else ""
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = "\n".join("<tr>" + "".join(c.render() for c in r) + "</tr>" for r in rows)
    cap = f"<caption>{caption}</caption>" if caption else ""
    return f"<table{ident}{cls}>{cap}<thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody>" \
           "</table>"


def png_data_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def figure_png(fig) -> bytes:
    """A matplotlib Figure rendered to PNG bytes (Agg)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def figure_block(png: bytes, caption: str, name: str) -> str:
    return (f'<figure data-figure="{esc(name)}"><img alt="{esc(name)}" src="{png_data_uri(png)}">'
            f"<figcaption>{caption}</figcaption></figure>")


def page(title: str, subtitle_lines: Sequence[str], body: str) -> str:
    sub = "".join(f"<p>{line}</p>" for line in subtitle_lines)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width\"><title>{esc(title)}</title>"
            f"<style>{STYLE}</style></head><body><header><h1>{esc(title)}</h1>{sub}</header>"
            f"<main>{body}</main><script>{SORT_SCRIPT}</script></body></html>\n")
