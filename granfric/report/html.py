"""A self-contained HTML document: inline CSS, figures as base64 PNG, MathML equations.

The page needs no network and no server: nothing is loaded from anywhere
else (no script at all, no external style sheet or font, images as ``data:``
URIs).  :class:`Chapter` holds one section of the document; :func:`page`
assembles the chapters with a table of contents.  The helpers return HTML
fragments with every text escaped (:func:`esc`); fragments that are already
HTML (MathML, links) are passed through :class:`Markup`.
"""
from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

__all__ = ["Chapter", "Markup", "esc", "figure", "image", "link", "number", "page", "paragraph", "table"]


class Markup(str):
    """A string that is already HTML (not escaped again)."""


def esc(x) -> str:
    """HTML of ``x``: :class:`Markup` as is, anything else as escaped text."""
    return x if isinstance(x, Markup) else html.escape(str(x))


def number(x, digits: int = 6, unit: str = "") -> str:
    """``x`` to ``digits`` significant digits with its unit, or an em dash for None/NaN."""
    if x is None or x != x:
        return "—"
    return f"{x:.{digits}g} {unit}".strip()


def paragraph(*parts) -> Markup:
    """One ``<p>`` of the escaped parts (Markup parts as they are), joined by nothing."""
    return Markup("<p>" + "".join(esc(p) for p in parts) + "</p>\n")


def link(href: str, text: str | None = None) -> Markup:
    """A relative link."""
    return Markup(f'<a href="{html.escape(href, quote=True)}">{esc(text if text is not None else href)}</a>')


def table(header: Sequence, rows: Iterable[Sequence], caption: str | None = None,
          cls: str = "data") -> Markup:
    """An HTML table; cells are escaped unless they are :class:`Markup`."""
    out = [f'<div class="scroll"><table class="{cls}">']
    if caption:
        out.append(f"<caption>{esc(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr></thead><tbody>")
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>")
    out.append("</tbody></table></div>\n")
    return Markup("".join(out))


def image(png: bytes, alt: str) -> Markup:
    """An ``<img>`` with the PNG inline as a ``data:`` URI."""
    if not png.startswith(b"\x89PNG"):
        raise ValueError(f"image {alt!r}: not PNG data")
    data = base64.b64encode(png).decode("ascii")
    return Markup(f'<img alt="{html.escape(alt, quote=True)}" src="data:image/png;base64,{data}">')


def figure(png: bytes, caption, anchor: str | None = None) -> Markup:
    """A numbered-by-the-reader ``<figure>``: the inline image and its caption (escaped unless Markup)."""
    ident = f' id="{html.escape(anchor, quote=True)}"' if anchor else ""
    return Markup(f"<figure{ident}>{image(png, str(caption)[:120])}"
                  f"<figcaption>{esc(caption)}</figcaption></figure>\n")


@dataclass
class Chapter:
    """One section of the document.

    Attributes
    ----------
    anchor : str
        The ``id`` of the section (the table of contents links to it).
    title : str
    body : list of str
        HTML fragments, in order.
    seconds : float
        Wall time of the computations behind it (printed in the table of contents).
    """

    anchor: str
    title: str
    body: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def add(self, *fragments: str) -> Chapter:
        """Append fragments (HTML); returns the chapter."""
        self.body.extend(fragments)
        return self

    def html(self, number_: int) -> str:
        return (f'<section id="{self.anchor}">\n<h2>{number_}. {esc(self.title)}</h2>\n'
                + "".join(self.body) + "</section>\n")


_CSS = """
body { font-family: "DejaVu Serif", Georgia, serif; max-width: 62rem; margin: 2rem auto; padding: 0 1.2rem;
       line-height: 1.45; color: #1a1a1a; background: #fff; }
h1 { font-size: 1.7rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.35rem; border-bottom: 1px solid #bbb; padding-bottom: 0.15rem; margin-top: 2.2rem; }
h3 { font-size: 1.1rem; margin-top: 1.4rem; }
.meta { color: #555; font-size: 0.92rem; }
nav.toc { background: #f6f6f2; border: 1px solid #ddd; padding: 0.5rem 1rem; font-size: 0.95rem; }
nav.toc ol { margin: 0.3rem 0; }
div.scroll { overflow-x: auto; max-width: 100%; }
table.data { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.88rem; }
table.data th, table.data td { border: 1px solid #ccc; padding: 0.2rem 0.45rem; vertical-align: top; }
table.data th { background: #efefea; text-align: left; }
table.data caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: 0.2rem; }
table.eqs td { vertical-align: middle; }
table.eqs td:nth-child(2) { min-width: 34rem; }
div.form { display: flex; align-items: center; gap: 0.8rem; }
div.form > span.meta { min-width: 4.2rem; }
div.form + div.form { border-top: 1px dotted #ccc; }
math[display="block"] { margin: 0.5rem 0; overflow-x: auto; overflow-y: hidden; }
td math[display="block"] { margin: 0.1rem 0; }
figure { margin: 1.2rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9rem; color: #333; margin-top: 0.3rem; }
.status-matches { color: #1b6e20; font-weight: bold; }
.status-erratum { color: #a31515; font-weight: bold; }
.sub { color: #b22222; font-weight: bold; } .sup { color: #1f4fa3; font-weight: bold; }
.other { color: #666; font-weight: bold; }
.note { background: #fbf7e6; border-left: 4px solid #d8c26a; padding: 0.4rem 0.8rem; }
code { font-size: 0.9em; background: #f3f3f3; padding: 0 0.15em; }
"""


def page(title: str, subtitle: str, chapters: Sequence[Chapter], footer: str = "") -> str:
    """The whole document: head with the inline style, title, contents, chapters, footer."""
    toc = "".join(f'<li><a href="#{c.anchor}">{esc(c.title)}</a> <span class="meta">({c.seconds:.1f} s)</span></li>'
                  for c in chapters)
    body = "".join(c.html(i + 1) for i, c in enumerate(chapters))
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
            f"<header><h1>{esc(title)}</h1>\n<p class=\"meta\">{esc(subtitle)}</p></header>\n"
            f"<nav class=\"toc\"><strong>Contents</strong><ol>{toc}</ol></nav>\n<main>\n{body}</main>\n"
            f"<footer class=\"meta\"><hr>{esc(footer)}</footer>\n</body>\n</html>\n")
