"""Reading velocity-step runs: the bundled files, and a one-line refusal (file and line) of a bad one."""
import numpy as np
import pytest

from granfric.fitting.labdata import BUNDLED, CITATION, DataError, bundled_path, load_velocity_step
from granfric.model.errors import GranfricError

HEADER = "Time(s)\tDispl(microns)\tFriction\tNormal_stress(MPa)\n"
GOOD_ROWS = "".join(f"{10 + 0.1 * i:.1f}\t{100 + 0.3 * i:.2f}\t0.6\t20.0\n" for i in range(20))


@pytest.mark.parametrize("name, rows", [("sepiolite", 16466), ("basalt", 5849)])
def test_the_bundled_runs_load(name, rows):
    d = load_velocity_step(name)
    assert len(d) == rows and d.t[0] == 0.0 and d.displacement[0] == 0.0
    assert np.all(np.diff(d.t) > 0) and d.normal_stress is not None
    assert d.source == CITATION and "doi:10.1130/GES02739.1" in d.source


def test_the_bundled_folder_keeps_the_licence_and_the_citation():
    folder = bundled_path("basalt").parent
    assert "Piercarlo Giacomel" in (folder / "LICENSE").read_text()
    readme = (folder / "README.md").read_text()
    assert "doi:10.1130/GES02739.1" in readme and all(f in readme for f in BUNDLED.values())


def test_a_file_without_the_normal_stress_loads(tmp_path):
    path = tmp_path / "run.txt"
    path.write_text("Time(s)\tDispl(microns)\tFriction\n" + "".join(
        f"{i}\t{2 * i}\t0.5\n" for i in range(12)))
    d = load_velocity_step(path)
    assert d.normal_stress is None and d.name == "run.txt" and d.t[-1] == 11.0


BAD = {
    "missing column": ("Time(s)\tFriction\n" + GOOD_ROWS, "line 1: columns"),
    "misnamed column": ("Time(s)\tPosition\tFriction\tNormal_stress(MPa)\n" + GOOD_ROWS, "line 1: columns"),
    "NaN row": (HEADER + GOOD_ROWS + "12.0\tnan\t0.6\t20.0\n", "line 22: a value is not finite"),
    "text": (HEADER + "10.0\t100\tabc\t20\n" + GOOD_ROWS, "line 2: not a number"),
    "short row": (HEADER + GOOD_ROWS[:200] + "11.5\t1.0\n", "columns, the header has 4"),
    "time backwards": (HEADER + GOOD_ROWS + "10.5\t200\t0.6\t20\n", "line 22: time 10.5 s does not increase"),
    "too few rows": (HEADER + "".join(GOOD_ROWS.splitlines(keepends=True)[:5]), "need at least 10"),
    "empty": ("", "the file is empty"),
}


@pytest.mark.parametrize("case", BAD)
def test_a_bad_file_is_refused_in_one_line_naming_file_and_line(tmp_path, case):
    text, expected = BAD[case]
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(DataError) as info:
        load_velocity_step(path)
    msg = str(info.value)
    assert expected in msg and "bad.txt" in msg and "\n" not in msg
    assert isinstance(info.value, GranfricError) and isinstance(info.value, ValueError)


def test_a_missing_file_names_the_bundled_runs(tmp_path):
    with pytest.raises(DataError, match=r"cannot read it.*sepiolite, basalt"):
        load_velocity_step(tmp_path / "nothing.txt")
