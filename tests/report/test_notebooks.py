"""Every notebook executes without error (nbclient), and is in sync with its generator."""
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

#: the slow tier (make test runs it, make test-fast does not)
pytestmark = pytest.mark.slow

NB_DIR = Path(__file__).resolve().parents[2] / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(NB_DIR)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors


@pytest.mark.parametrize("builder", sorted(NB_DIR.glob("_build_*.py")), ids=lambda p: p.stem)
def test_notebook_matches_generator(builder, tmp_path):
    # run the generator on a copy so the committed notebook is not touched
    copy = tmp_path / builder.name
    copy.write_text(builder.read_text())
    subprocess.run([sys.executable, str(copy)], check=True, capture_output=True)
    produced = sorted(tmp_path.glob("*.ipynb"))
    assert produced, f"{builder.name} wrote no notebook"
    for nb in produced:
        committed = NB_DIR / nb.name
        src = lambda f: [(c.cell_type, c.source) for c in nbformat.read(f, 4).cells]
        assert committed.exists() and src(committed) == src(nb), (
            f"{committed.name} is stale: run python notebooks/{builder.name}")
