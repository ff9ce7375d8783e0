"""The first-run notice of the compiled kernels (issue 16): said once, only when numba's
cache is empty."""

import importlib.util
import io
import os
import subprocess
import sys
from pathlib import Path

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


def _in_tree_cache(monkeypatch) -> None:
    """numba's in-tree cache next to the source, whatever NUMBA_CACHE_DIR the environment
    set (numba reads it once, at import, into its config)."""
    from numba.core import config

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(config, "CACHE_DIR", "")


def test_an_empty_cache_is_seen_and_a_filled_one_is_not(tmp_path, monkeypatch):
    """A kernel in a fresh directory (its __pycache__ empty) needs compiling; after one call
    it does not, and a new process's dispatcher of the same source finds the cache."""
    _in_tree_cache(monkeypatch)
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


def test_with_arguments_only_their_signature_counts(tmp_path, monkeypatch):
    """A kernel cached for float arguments still needs compiling for int ones (the engine's
    kernel is specialised per scene by the type of partial_stick), in this process and
    from the on-disk cache of another."""
    _in_tree_cache(monkeypatch)
    (tmp_path / "signature_probe.py").write_text(PROBE)
    module = _import_probe(tmp_path, "signature_probe")
    if getattr(module.probe, "_cache", None) is None:
        pytest.skip("numba keeps no on-disk cache here")
    assert compiled.needs_compilation(module.probe, (1.0,))
    assert module.probe(1.0) == 2.0
    assert not compiled.needs_compilation(module.probe, (1.0,))
    assert compiled.needs_compilation(module.probe, (1,))
    again = _import_probe(tmp_path, "signature_probe")
    assert not compiled.needs_compilation(again.probe, (2.5,))
    assert compiled.needs_compilation(again.probe, (1,))


CALLEE = """
from numba import njit


@njit(cache=True)
def offset():
    return {value}
"""

CALLER = """
from numba import njit

from {callee} import offset


@njit(cache=True)
def kernel(x):
    return x + offset()
"""


def test_a_changed_callee_module_is_not_run_from_a_stale_cache(tmp_path, monkeypatch):
    """numba stamps a kernel's cache with its own file only: after the callee's module
    changes, a new process would load the old compiled callee. refresh_if_sources_changed
    drops the kernel's cache then, so the kernel sees the new callee."""
    import sys

    _in_tree_cache(monkeypatch)
    monkeypatch.syspath_prepend(str(tmp_path))
    callee, caller = "stale_probe_callee", "stale_probe_caller"
    (tmp_path / f"{caller}.py").write_text(CALLER.format(callee=callee))

    def fresh_kernel(value):
        (tmp_path / f"{callee}.py").write_text(CALLEE.format(value=value))
        for name in (callee, caller):
            sys.modules.pop(name, None)
        module = _import_probe(tmp_path, caller)
        return module.kernel, sys.modules[callee]

    kernel, callee_module = fresh_kernel(1.0)
    if getattr(kernel, "_cache", None) is None:
        pytest.skip("numba keeps no on-disk cache here")
    assert not compiled.refresh_if_sources_changed(kernel, callee_module)  # nothing cached
    assert kernel(1.0) == 2.0
    kernel, callee_module = fresh_kernel(1.0)
    assert not compiled.refresh_if_sources_changed(kernel, callee_module)  # unchanged
    assert kernel(1.0) == 2.0
    kernel, callee_module = fresh_kernel(5.0)
    assert compiled.refresh_if_sources_changed(kernel, callee_module)
    assert kernel(1.0) == 6.0


def test_the_notice_is_printed_once_and_only_for_an_empty_cache(monkeypatch):
    monkeypatch.setattr(compiled, "_announced", False)
    stream = io.StringIO()
    monkeypatch.setattr(compiled, "needs_compilation", lambda kernel, args=None: False)
    assert not compiled.announce_compilation(integrate, stream=stream)
    assert stream.getvalue() == ""
    # the fake empty-cache condition
    monkeypatch.setattr(compiled, "needs_compilation", lambda kernel, args=None: True)
    assert compiled.announce_compilation(integrate, stream=stream)
    assert not compiled.announce_compilation(integrate, stream=stream)
    text = stream.getvalue()
    assert text.count("\n") == 1
    assert "compiling" in text and "cached" in text


def test_the_notice_goes_to_stderr(monkeypatch, capsys):
    monkeypatch.setattr(compiled, "_announced", False)
    monkeypatch.setattr(compiled, "needs_compilation", lambda kernel, args=None: True)
    compiled.announce_compilation(integrate)
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "first run" in captured.err


CACHED_IN_A_NEW_PROCESS = """
import sys
from chaosmeas.sim import compiled, engine
from chaosmeas.sim.scene import load_scene
if sys.argv[1] == "fill":
    import numpy as np
    scene = load_scene("model_a")
    model = scene.build_model()
    modes = np.zeros(model.n_contacts, dtype=np.int64)
    engine.decide_initial_modes(engine.kernel_model(model), 0.0, scene.y0.copy(), modes)
    cache = getattr(engine.decide_initial_modes, "_cache", None)
    print("cached" if getattr(cache, "_cache_file", None) is not None else "no cache")
else:
    print(compiled.needs_compilation(engine.decide_initial_modes))
"""


def test_importing_the_engine_keeps_a_filled_cache(tmp_path):
    """The engine guards each kernel's cache with one fingerprint of its sources: a kernel
    guarded twice with different module sets (decide_initial_modes was) had its cache
    dropped on every import, recompiled and announced on every cached run."""
    script = tmp_path / "cached_probe.py"
    script.write_text(CACHED_IN_A_NEW_PROCESS)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    root = Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")])

    def needs(mode):
        done = subprocess.run(
            [sys.executable, str(script), mode], env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr
        return done.stdout.strip().splitlines()[-1]

    if needs("fill") != "cached":
        pytest.skip("numba keeps no on-disk cache here")
    assert needs("check") == "False"
