"""Shared test configuration."""
import os
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("ci", max_examples=40, deadline=None, derandomize=True)
settings.register_profile("dev", max_examples=40, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

#: the tests' own derivation and kernel cache, kept between sessions in the checkout (never the
#: user's): every entry is keyed by a fingerprint of the sources it came from, so an edit to the
#: model or to a generator misses it; tests of the cache itself use their own empty directories
TEST_CACHE = Path(__file__).resolve().parents[1] / ".granfric_cache" / "tests"
#: for the whole session too: session- and module-scoped fixtures (the quick report, the phase
#: diagrams) are set up before the autouse fixture below, and would otherwise use (and compile every
#: kernel into) the caller's GRANFRIC_CACHE_DIR, e.g. CI's .granfric_cache
os.environ["GRANFRIC_CACHE_DIR"] = str(TEST_CACHE)


@pytest.fixture(autouse=True)
def _isolated_cache(monkeypatch):
    """Tests share the checkout's test cache (see :data:`TEST_CACHE`)."""
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(TEST_CACHE))


#: the longest groups on a cold cache (measured on a fresh clone, 12-20: the report group with the notebooks
#: and the quick report, 222 s; the compiled scenes against scipy, 114 s; the phase diagrams, 101 s), started
#: first so that no worker is left running one of them alone at the end
FIRST = ("report", "scenes/test_compiled_scenes.py", "scenes/test_phase.py")


def pytest_collection_modifyitems(config, items):
    """On a pytest-xdist worker (``make test``: ``-n 2 --dist loadgroup``), group what shares set-up.

    A test file is one group: its module fixtures (the phase diagrams of
    ``tests/scenes/test_phase.py``) are built once, not on both
    workers.  The report tests are one group: they share the session's quick report
    (``tests/report/conftest.py``), which each worker would otherwise build.  The groups of
    :data:`FIRST` are scheduled first.  A run without workers is left as collected.
    """
    if not hasattr(config, "workerinput"):
        return
    tests = Path(__file__).resolve().parent
    groups = {}
    for item in items:
        rel = Path(str(item.path)).resolve().relative_to(tests)
        groups[item] = "report" if rel.parts[0] == "report" else rel.as_posix()
        if not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(groups[item]))
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda it: rank.get(groups[it], len(FIRST)))
