"""The main job's report (without figures and notebooks, which have their own tests)."""
import json

from granfric.report.build import build_report


def test_report_sections(tmp_path):
    logged = []
    index = build_report(tmp_path, figures=False, notebooks=False, progress=False, log=logged.append)
    text = index.read_text()
    for f in ("equations.md", "stability.md", "stability.json", "hopf.md", "hopf_dry.png",
              "work_precision.md", "derivations/closed_forms.tex"):
        assert (tmp_path / f).exists() and f in text, f
    eq = (tmp_path / "equations.md").read_text()
    assert eq.count("| matches |") == 8 and "| erratum:" in eq and "Eq. (12) | erratum" in eq
    stab = json.loads((tmp_path / "stability.json").read_text())
    assert set(stab) == {"dry", "dry_fit", "wet", "relax"}
    assert stab["dry"]["stable"] is False and stab["relax"]["hopf"]["exists"] is False
    assert "Bautin" in (tmp_path / "hopf.md").read_text()
    assert any(line.startswith("stability dry ") for line in logged)
