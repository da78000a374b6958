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
