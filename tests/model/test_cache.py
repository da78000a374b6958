"""The derivation cache: reused across processes, invalidated when the model changes."""
import pickle

import pytest
import sympy as sp

from granfric.model import cache as _cache


@pytest.fixture(autouse=True)
def _fresh_memory():
    _cache.clear_memory()
    yield
    _cache.clear_memory()


def test_second_call_reads_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return {"x": sp.Symbol("x", positive=True) ** 2}

    first = _cache.cached("demo", compute)
    _cache.clear_memory()  # as a new process would be
    second = _cache.cached("demo", compute)
    assert calls == [1] and first == second
    files = list(tmp_path.glob("demo-*.pkl"))
    assert len(files) == 1 and pickle.loads(files[0].read_bytes()) == first


def test_model_change_invalidates(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    calls = []
    _cache.cached("demo", lambda: calls.append(1) or 1)
    _cache.clear_memory()
    real = _cache.fingerprint
    monkeypatch.setattr(_cache, "fingerprint", lambda extra="": real("edited model source"))
    _cache.cached("demo", lambda: calls.append(2) or 2)
    assert calls == [1, 2]


def test_fingerprint_covers_model_source():
    assert "granfric.model.equations" in _cache.FINGERPRINT_MODULES
    assert "granfric.model.derivation" in _cache.FINGERPRINT_MODULES
    assert _cache.fingerprint() != _cache.fingerprint("x")


def test_disabled_and_corrupt(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", "off")
    assert _cache.cache_dir() is None
    assert _cache.cached("demo-off", lambda: 5) == 5
    monkeypatch.setenv("GRANFRIC_CACHE_DIR", str(tmp_path))
    _cache.clear_memory()
    (tmp_path / f"demo2-{_cache.fingerprint()}.pkl").write_bytes(b"garbage")
    assert _cache.cached("demo2", lambda: 7) == 7
