"""``granfric report``: the options reach build_report; a bad --out is one line and exit status 2."""
from granfric.cli import main


def test_cli_passes_quick_and_notebooks(monkeypatch, tmp_path, capsys):
    import granfric.report.build as build
    seen = {}

    def fake(out, **kw):
        seen.update(kw, out=out)
        return tmp_path / "index.md"
    monkeypatch.setattr(build, "build_report", fake)
    assert main(["report", "--out", str(tmp_path), "--quick", "--notebooks", "--quiet"]) == 0
    assert seen["quick"] is True and seen["notebooks"] is True and seen["figures"] is True
    assert seen["out"] == str(tmp_path) and seen["progress"] is False
    assert "index.html" in capsys.readouterr().out


def test_cli_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("x")
    assert main(["report", "--out", str(f), "--quick", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "out = " in err[0] and "not a directory" in err[0]
