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


def test_cli_notebook_failure_is_one_line_and_status_1(monkeypatch, tmp_path, capsys):
    import granfric.report.build as build

    def failing(out, **kw):
        raise build.NotebookError("report written to x, but 1 notebook(s) failed: notebooks/a.html: ValueError")
    monkeypatch.setattr(build, "build_report", failing)
    assert main(["report", "--out", str(tmp_path), "--notebooks", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "notebook(s) failed" in err[0]


def test_failing_notebook_cell_is_reported(tmp_path):
    import nbformat

    from granfric.report.build import _execute
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1"),
                                         nbformat.v4.new_code_cell("raise ValueError('boom')")])
    status = _execute(nb, tmp_path)
    assert status == "execution failed in this run: ValueError: boom in cell 2"
    assert nb.cells[0].execution_count == 1  # executed up to the failing cell
    ok = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(2 + 2)")])
    assert _execute(ok, tmp_path) == "executed in this run" and ok.cells[0].outputs[0]["text"] == "4\n"
