"""The main job's report: the markdown files, their content and the log (on the quick report)."""
import json


def test_report_sections(quick_report):
    out, logged, _seconds = quick_report
    text = (out / "index.md").read_text()
    for f in ("equations.md", "stability.md", "stability.json", "hopf.md", "hopf_dry.png",
              "work_precision.md", "derivations/lzh_closed_forms.tex", "figures/f2.png", "index.html",
              "notebooks/hopf_normal_form.html"):
        assert (out / f).exists() and f in text, f
    eq = (out / "equations.md").read_text()
    assert eq.count("| matches |") == 8 and "| erratum:" in eq and "Eq. (12) | erratum" in eq
    stab = json.loads((out / "stability.json").read_text())
    assert set(stab) == {"dry", "dry_fit", "wet", "relax"}
    assert stab["dry"]["stable"] is False and stab["relax"]["hopf"]["exists"] is False
    assert "Bautin" in (out / "hopf.md").read_text()
    assert any(line.startswith("stability dry ") for line in logged)
    assert any(line.startswith("notebook ") and "not executed" in line for line in logged)
