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


@pytest.fixture(autouse=True)
def _isolated_cache(monkeypatch):
    """Tests share the checkout's test cache (see :data:`TEST_CACHE`)."""
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(TEST_CACHE))
