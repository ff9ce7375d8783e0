"""The first-run notice of the compiled kernels (issue 16): said once, only when numba's
cache is empty."""

import importlib.util
import io

import pytest

from chaosmeas.sim import compiled
from chaosmeas.sim.engine import integrate

PROBE = """
from numba import njit


@njit(cache=True)
def probe(x):
    return x + 1.0
"""


def _import_probe(directory, name):
    path = directory / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_an_empty_cache_is_seen_and_a_filled_one_is_not(tmp_path, monkeypatch):
    """A kernel in a fresh directory (its __pycache__ empty) needs compiling; after one call
    it does not, and a new process's dispatcher of the same source finds the cache."""
    # numba's in-tree cache next to the source, not a NUMBA_CACHE_DIR of the environment
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    (tmp_path / "first_run_probe.py").write_text(PROBE)
    module = _import_probe(tmp_path, "first_run_probe")
    if getattr(module.probe, "_cache", None) is None:
        pytest.skip("numba keeps no on-disk cache here")
    assert compiled.needs_compilation(module.probe)
    assert module.probe(1.0) == 2.0
    assert not compiled.needs_compilation(module.probe)
    again = _import_probe(tmp_path, "first_run_probe")
    assert again.probe is not module.probe
    assert not compiled.needs_compilation(again.probe)


def test_the_notice_is_printed_once_and_only_for_an_empty_cache(monkeypatch):
    monkeypatch.setattr(compiled, "_announced", False)
    stream = io.StringIO()
    monkeypatch.setattr(compiled, "needs_compilation", lambda kernel: False)
    assert not compiled.announce_compilation(integrate, stream=stream)
    assert stream.getvalue() == ""
    # the fake empty-cache condition
    monkeypatch.setattr(compiled, "needs_compilation", lambda kernel: True)
    assert compiled.announce_compilation(integrate, stream=stream)
    assert not compiled.announce_compilation(integrate, stream=stream)
    text = stream.getvalue()
    assert text.count("\n") == 1
    assert "compiling" in text and "cached" in text


def test_the_notice_goes_to_stderr(monkeypatch, capsys):
    monkeypatch.setattr(compiled, "_announced", False)
    monkeypatch.setattr(compiled, "needs_compilation", lambda kernel: True)
    compiled.announce_compilation(integrate)
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "first run" in captured.err
