"""index.html of `pathfollow reproduce`: one page linking the figures, report.md and the 3-D view of
each case (plain HTML, no script)."""

from __future__ import annotations

import html
from pathlib import Path

from ._cases import FIGURES


def view_name(parametrisation: str, kp: float) -> str:
    """The file of a case's 3-D view, e.g. view-linear-kp0.05.html."""
    return f"view-{parametrisation}-kp{kp:g}.html"


def _link(href: str, text: str) -> str:
    return f'<a href="{html.escape(href)}">{html.escape(text)}</a>'


def write_index(path: Path, views: list[tuple[str, str]], beyond: bool = False) -> Path:
    """Writes index.html: the figures (PNG thumbnails linking their SVG, with their CSV), the
    report and `views` ((file, label) of each case's view)."""
    rows = []
    for figs in FIGURES:
        numbers = [(figs.trajectory, "trajectories"), (figs.e_2, "e₂"), (figs.e_3, "e₃"), (figs.e_s, "eₛ")]
        cells = "".join(
            f'<figure><a href="fig{n:02d}.svg"><img src="fig{n:02d}.png" alt="Figure {n}" width="280"></a>'
            f'<figcaption>Figure {n}: {what} ({figs.parametrisation} s_d) · {_link(f"fig{n:02d}.csv", "data")}</figcaption></figure>'
            for n, what in numbers)
        rows.append(f"<h2>s_d {html.escape(figs.parametrisation)}: Figures {figs.trajectory}–{figs.e_s}</h2><div>{cells}</div>")
    if beyond:
        cells = "".join(f'<figure><a href="{n}.svg"><img src="{n}.png" alt="{n}" width="280"></a>'
                        f'<figcaption>{n} · {_link(f"{n}.csv", "data")}</figcaption></figure>'
                        for n in ("fig_singularity", "fig_erratum"))
        rows.append(f"<h2>Past the paper</h2><div>{cells}</div>")
    items = "".join(f"<li>{_link(f, label)}</li>" for f, label in views)
    body = (
        "<h1>Mazur, Płaskonka, Kaczmarek (2015), section 5, reproduced by pathfollow</h1>"
        f"<p>{_link('report.md', 'report.md')}: every number behind the figures and the paper's claims checked on the data.</p>"
        f"<h2>The cases in 3-D</h2><p>Each page shows the RTR following the helix (offline, any browser):</p><ul>{items}</ul>"
        + "".join(rows)
    )
    page = ('<!doctype html><html lang="en"><head><meta charset="utf-8"><title>pathfollow: the paper reproduced</title>'
            "<style>body{font:14px system-ui,sans-serif;margin:16px 24px;color:#222}figure{display:inline-block;margin:8px}"
            "figcaption{font-size:12px;max-width:280px}</style></head><body>" + body + "</body></html>\n")
    Path(path).write_text(page, encoding="utf-8")
    return Path(path)
