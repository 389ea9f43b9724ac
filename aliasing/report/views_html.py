"""The views' interactive page: vtk.js drops VTK's 2D text, so the panels' titles are overlaid as
HTML on the page trame-pyvista's ``export_html`` writes."""

from __future__ import annotations

from pathlib import Path

__all__ = ["add_titles"]


def add_titles(page, titles):
    """Overlay each panel's title on the vtk.js page, at its viewport (x0, y0, x1, y1 from the
    bottom left, as fractions of the window), since vtk.js does not carry VTK's 2D text. The page
    replaces the body's content when it loads, so the titles hang from the document element."""
    import html
    import json

    divs = "".join(
        f'<div style="position:fixed;left:{100 * x0:.3f}%;top:{100 * (1 - y1):.3f}%;max-width:{100 * (x1 - x0):.3f}%;'
        f'padding:1px 4px;font:12px/1.3 sans-serif;white-space:pre;background:rgba(255,255,255,.75);pointer-events:none;z-index:10"'
        f' class="panel-title">{html.escape(text)}</div>'
        for (x0, y0, x1, y1), text in titles.items())
    script = ("<script>(function () { var d = document.createElement('div'); d.id = 'panel-titles'; "
              f"d.innerHTML = {json.dumps(divs).replace('</', '<' + chr(92) + '/')}; document.documentElement.appendChild(d); }})();</script>")
    path = Path(page)
    text = path.read_text(encoding="utf-8")
    if "</body>" in text:
        path.write_text(text.replace("</body>", script + "</body>", 1), encoding="utf-8")
