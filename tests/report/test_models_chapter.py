"""The chapter "Friction laws" of index.html: one section per built-in model, its numbers recomputed here."""
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from granfric.model.catalog import builtin_models, load_model
from granfric.report.build import CHAPTER_ORDER


@pytest.fixture(scope="module")
def chapter(quick_report):
    text = (quick_report[0] / "index.html").read_text(encoding="utf-8")
    m = re.search(r'<section id="models">(.*?)</section>', text, flags=re.S)
    assert m, "no chapter 'models' in index.html"
    return m.group(1)


def _model_html(chapter: str, name: str) -> str:
    parts = chapter.split('<div class="model" id="model-')[1:]
    found = [part for part in parts if part.startswith(f'{name}">')]
    assert len(found) == 1, name
    return found[0]


def _cell(section: str, preset: str, quantity: str) -> float:
    """The 'computed' cell of a check row (preset, quantity, reference, computed, expected, difference)."""
    row = re.search(rf"<tr><td>{re.escape(preset)}</td><td>{re.escape(quantity)}</td><td>[^<]*</td>"
                    r"<td>([^<]+)</td><td>([^<]+)</td><td>([^<]+)</td></tr>", section)
    assert row, (preset, quantity)
    return float(row.group(1))


def test_after_hopf_one_section_per_model(chapter):
    assert CHAPTER_ORDER.index("models") == CHAPTER_ORDER.index("hopf") + 1
    ids = re.findall(r'<div class="model" id="model-([^"]+)">', chapter)
    assert ids == list(builtin_models())
    for name in ids:
        sec = _model_html(chapter, name)
        model = load_model(name)
        assert f"<h3>{name}</h3>" in sec and model.reference in sec.replace("&amp;", "&")
        assert ("It can stick" in sec) == model.can_stick
        assert sec.count("<math ") == 1 + len(model.state)     # the friction law and each evolution law
        assert '<img alt="k*(V) of' in sec
    assert "40 velocities each (quick mode" in chapter


def test_rate_state_numbers_are_ruinas(chapter):
    for name in ("rate-state-ageing", "rate-state-slip"):
        sec = _model_html(chapter, name)
        p = load_model(name).values("lab")
        ruina = p["sigma"] * (p["b"] - p["a"]) / p["Dc"]
        rice_ruina = ruina * (1 + p["m"] * p["V"] ** 2 / (p["sigma"] * p["a"] * p["Dc"]))
        assert _cell(sec, "lab", "k*_qs") == pytest.approx(ruina, rel=1e-11)
        assert _cell(sec, "lab", "k*") == pytest.approx(rice_ruina, rel=1e-11)
        assert rice_ruina != pytest.approx(ruina, rel=1e-9)    # the inertial correction is resolved
        # the steady-sliding table shows the same k* (8 digits)
        assert f"<td>{rice_ruina:.8g} N/m</td>" in sec and f"<td>{ruina:.8g} N/m</td>" in sec


def test_lzh_round_trip_measured(chapter):
    from granfric.analysis.numeric import hopf_omega, k_star, k_star_quasistatic
    from granfric.model.params import preset
    sec = _model_html(chapter, "lzh")
    for name in ("dry", "wet"):
        # the model file's analysis against the closed forms of Eqs. 9 and 10 and omega of Sec. IV
        p = preset(name)
        assert _cell(sec, name, "k*") == pytest.approx(float(k_star(p)), rel=1e-11)
        assert _cell(sec, name, "k*_qs") == pytest.approx(float(k_star_quasistatic(p)), rel=1e-11)
        assert _cell(sec, name, "omega") == pytest.approx(float(hopf_omega(p)), rel=1e-11)
    worst = float(re.search(r"Largest relative difference: ([0-9.e+-]+)\.", sec).group(1))
    assert 0 <= worst < 1e-9


def test_criticality_segments_and_bautin(chapter):
    sec = _model_html(chapter, "rate-state-ageing")
    # the inertial curve changes from sub- to supercritical at a certified Bautin point; quasi-static degenerate
    assert re.search(r"<td>lab</td><td>inertial</td>.*?subcritical.*?<td>lab</td><td>inertial</td>.*?"
                     r"supercritical", sec, flags=re.S)
    assert re.search(r"<td>lab</td><td>quasi-static</td>(<td>[^<]+</td>){2}<td><span class=\"other\">"
                     r"degenerate</span>", sec)
    iv = re.search(r"<td>lab</td><td>inertial</td><td>[^<]+</td><td>\[([0-9.e+-]+), ([0-9.e+-]+)\]</td>", sec)
    lo, hi = float(iv.group(1)), float(iv.group(2))
    assert 1e-9 < lo <= hi < 1e-2 and (hi - lo) / lo < 1e-9


def test_two_state_pair_on_the_axis(chapter):
    sec = _model_html(chapter, "rate-state-two")
    assert abs(_cell(sec, "lab", "Re λ / |Im λ| at k*")) < 1e-10
    assert _cell(sec, "lab", "|Im λ| at k* (rad/s)") > 0


def test_mathml_well_formed(chapter):
    maths = re.findall(r"<math\b.*?</math>", chapter, flags=re.S)
    assert len(maths) == sum(1 + len(load_model(n).state) for n in builtin_models())
    for m in maths:
        root = ET.fromstring(m)
        assert root.tag.endswith("math") and len(list(root.iter())) > 5


def test_markdown_and_log(quick_report):
    out, logged, _s = quick_report
    md = (out / "models.md").read_text(encoding="utf-8")
    assert [ln[3:] for ln in md.splitlines() if ln.startswith("## ")] == list(builtin_models())
    assert "[models.md](models.md)" in (out / "index.md").read_text(encoding="utf-8")
    lines = [ln for ln in logged if ln.startswith("model ")]
    assert len(lines) == len(builtin_models())
    worst = [float(ln.rsplit(" ", 1)[1]) for ln in lines]
    assert np.all(np.array(worst) < 1e-9)
