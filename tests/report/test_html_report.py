"""index.html: self-contained, in the order of a paper, its numbers those of independent computations."""
import base64
import re
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from granfric.analysis import numeric as N
from granfric.model.params import preset
from granfric.report.build import CHAPTER_ORDER
from granfric.report.figures import FIGURE_LABELS
from granfric.report.run_chapters import read_benchmarks

ROOT = Path(__file__).resolve().parents[2]


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


@pytest.fixture(scope="module")
def page(quick_report):
    out = quick_report[0]
    text = (out / "index.html").read_text(encoding="utf-8")
    parser = _Tags()
    parser.feed(text)
    return out, text, parser.tags


def test_nothing_loaded_from_elsewhere(page):
    out, text, tags = page
    names = {t for t, _a in tags}
    assert "script" not in names and "link" not in names and "iframe" not in names
    assert "url(" not in text.split("</style>")[0]
    imgs = [a["src"] for t, a in tags if t == "img"]
    assert len(imgs) >= len(FIGURE_LABELS)
    for src in imgs:
        head, data = src.split(",", 1)
        assert head == "data:image/png;base64" and base64.b64decode(data).startswith(b"\x89PNG")
    for t, a in tags:
        href = a.get("href")
        if t == "a" and href and not href.startswith("#"):
            assert "://" not in href and (out / href).is_file(), href
        if t == "a" and href and href.startswith("#"):
            assert f'id="{href[1:]}"' in text, href


def test_chapters_in_reading_order_and_every_figure(page):
    _out, text, tags = page
    ids = [a["id"] for t, a in tags if t == "section"]
    assert ids == list(CHAPTER_ORDER)
    for label in FIGURE_LABELS:
        assert f'id="fig-{label}"' in text, label
    assert text.count("What the paper's caption leaves open, from the scene's notes") == len(FIGURE_LABELS)


def test_mathml_well_formed(page):
    _out, text, _tags = page
    maths = re.findall(r"<math\b.*?</math>", text, flags=re.S)
    assert len(maths) >= 30
    for m in maths:
        ET.fromstring(m)  # well-formed XML, numeric character references only
        assert not re.search(r"&[A-Za-z]+;", m.replace("&lt;", "").replace("&gt;", "").replace("&amp;", ""))
    assert sum("<mfrac>" in m for m in maths) >= 20


def test_numbers_match_independent_computations(page):
    _out, text, _tags = page
    # the Hopf point at k = 800 N/m: the Jacobian there has a purely imaginary pair
    vh = float(re.search(r"inertial Hopf point is at V_H = ([0-9.e+-]+) m/s", text).group(1))
    ev = N.eigenvalues(preset("dry").replace(k=800.0, V=vh))
    pair = ev[np.argmax(np.abs(ev.imag))]
    assert abs(pair.real) < 1e-6 * abs(pair.imag)
    # Eq. (12): the derived slope equals a central difference of Eq. (11) at the dry preset
    fd = float(re.search(r"gives dF_c/dV = ([0-9.e+-]+) kg/s", text).group(1))
    p = preset("dry")
    h = 1e-3 * p.V
    ref = (N.steady_friction(p, V=p.V + h) - N.steady_friction(p, V=p.V - h)) / (2 * h)
    assert fd == pytest.approx(float(ref), rel=1e-5)
    assert f"{float(N.k_star(preset('dry'))):.6g} N/m" in text


def test_cycles_window_stated_and_drawn(page):
    """The window V_H..V_F from the continuation; V_F a turning point where direct runs split."""
    _out, text, _tags = page
    m = re.search(r"the bistable window is V_H \.\. V_F = \[([0-9.e+-]+), ([0-9.e+-]+)\] m/s", text)
    vh, vf = float(m.group(1)), float(m.group(2))
    assert 1.003 < vf / vh < 1.005
    for anchor in ("fig-bifurcation", "fig-fold-curve"):
        assert f'id="{anchor}"' in text
    p = preset("dry", k=800.0)
    ev = N.eigenvalues(p.replace(V=vf))
    assert np.all(ev.real < 0)  # steady sliding is stable at V_F: the window lies on the subcritical side


def test_phase_diagram_disagreement_stated(page, quick_report):
    _out, text, _tags = page
    logged = quick_report[1]
    for scene in ("f11", "f12"):
        line = next(ln for ln in logged if ln.startswith(f"phase {scene} against"))
        n_wrong, n_compared = map(int, re.search(r"(\d+)/(\d+) points", line).groups())
        assert n_compared > 0
        assert f"{n_wrong}/{n_compared} = {n_wrong / n_compared:.3f}" in text


def test_benchmarks_quoted_with_file_and_date(page):
    _out, text, _tags = page
    quote = read_benchmarks(ROOT / "README.md")
    if quote is None:
        assert "No recorded benchmark results" in text
        return
    assert quote.dates and all(d in text for d in quote.dates)
    assert f"Quoted from {quote.source}" in text
    assert "hysteresis window" in text.lower()
