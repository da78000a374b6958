"""One quick report for the tests of the report layer (built once per session)."""
import time

import pytest

from granfric.report.build import build_report


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory):
    """``(directory, log lines, wall seconds)`` of ``build_report(quick=True)``."""
    out = tmp_path_factory.mktemp("report")
    logged: list[str] = []
    t0 = time.perf_counter()
    build_report(out, quick=True, progress=False, log=logged.append)
    return out, logged, time.perf_counter() - t0


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """A test that reads the quick report (built once per session, a minute) is in the slow tier."""
    for item in items:
        if "quick_report" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)
