"""The pieces of the HTML report: MathML printing, the benchmark quote, the boundary check."""
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

from granfric.analysis.numeric import k_star
from granfric.model.equations import TILDE
from granfric.model.params import preset
from granfric.report.html import Markup, esc, image, table
from granfric.report.mathml import mathml
from granfric.report.run_chapters import boundary_check, read_benchmarks

MML = "{http://www.w3.org/1998/Math/MathML}"


def test_mathml_tilde_fraction_and_derivative():
    t = sp.Symbol("t")
    root = ET.fromstring(mathml(TILDE["eta"] / TILDE["m"], lhs="x", label="(4)"))
    assert root.get("display") == "block"
    overs = root.findall(f".//{MML}mover")
    assert len(overs) == 2 and all(o.get("accent") == "true" and o[1].text == "~" for o in overs)
    assert root.find(f".//{MML}mfrac") is not None and root.findall(f".//{MML}mtext")[-1].text == "(4)"
    d2 = mathml(sp.Function("x")(t).diff(t, 2), display=False)
    den = ET.fromstring(d2).find(f".//{MML}mfrac")[1]
    assert [e.tag.removeprefix(MML) for e in den.iter()][1:] == ["mi", "msup", "mi", "mn"]  # d t^2
    assert "&dd;" not in d2 and "&InvisibleTimes;" not in mathml(sp.Symbol("a") * sp.Symbol("b"))


def test_html_helpers_escape_and_check():
    assert esc("<b>") == "&lt;b&gt;" and esc(Markup("<b>")) == "<b>"
    assert "<td>&lt;x&gt;</td>" in table(["h"], [["<x>"]])
    with pytest.raises(ValueError, match="not PNG"):
        image(b"GIF89a", "x")


def test_read_benchmarks(tmp_path):
    md = tmp_path / "R.md"
    md.write_text("# T\n\n## Measured cost\n\nIntro.\n\nMeasured on 2026-01-02 and 2026-01-03, 2 cores:\n\n"
                  "| what | result | script |\n|---|---|---|\n| a thing | 3x | `b.py` |\n| hysteresis window | "
                  "V_H = 1e-4 | `h.py` |\n\n## Next\n\n| x |\n|---|\n| y |\n")
    q = read_benchmarks(md)
    assert q.dates == ("2026-01-02", "2026-01-03") and q.intro.startswith("Measured on")
    assert q.rows == [["a thing", "3x", "b.py"], ["hysteresis window", "V_H = 1e-4", "h.py"]]
    assert q.find("hysteresis")[2] == "h.py" and q.find("nothing") is None
    assert read_benchmarks(md, heading="Absent") is None and read_benchmarks(tmp_path / "none.md") is None


def test_boundary_check_counts_the_wrong_side():
    p = preset("dry_fit")
    V = np.geomspace(1e-5, 1e-1, 5)
    ks = np.asarray(k_star(p, V=V), float)
    k = np.geomspace(0.5 * ks.min(), 2 * ks.max(), 4)
    # everything steady except one undecided point: wrong exactly where k < k*(V)
    comb = np.full((len(k), len(V)), "steady", dtype=object)
    comb[0, 0] = "undecided"
    pd = SimpleNamespace(params=p, V=V, k=k, inertia=True, combined=comb.astype(str))
    c = boundary_check("x", pd)
    below = [(i, j) for i in range(len(k)) for j in range(len(V)) if k[i] < ks[j] and (i, j) != (0, 0)]
    assert c.n_points == 20 and c.n_compared == 19 and c.n_wrong == len(below) > 0
    assert c.max_distance == pytest.approx(max(ks[j] - k[i] for i, j in below))
    assert c.fraction == pytest.approx(len(below) / 19)
    # the classification of linear theory is never wrong
    right = np.where(k[:, None] < ks[None, :], "stick-slip", "steady")
    c2 = boundary_check("y", SimpleNamespace(params=p, V=V, k=k, inertia=True, combined=right))
    assert c2.n_wrong == 0 and c2.max_distance == 0.0 and c2.max_factor == 1.0


def test_bautin_row_sides():
    from granfric.report.chapters import _bautin_row
    row = lambda l2, **kw: _bautin_row("p", SimpleNamespace(V=1e-3, k_star=1.0, omega=2.0, l2=l2, **kw))
    assert row(-1.0)[-1].endswith("subcritical side") and row(2.0)[-1].endswith("supercritical side")
    unknown = row(float("nan"), V_interval=(1e-3, 1.0000001e-3), l2_enclosure=(-np.inf, np.inf))
    assert "unknown" in unknown[-1] and unknown[2].startswith("[0.001, ") and unknown[6] == "[-inf, inf]"
