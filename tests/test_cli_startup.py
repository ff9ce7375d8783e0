"""``chaosmeas --help`` stays light: no heavy package is imported to build the parser
(issue 13; the wall time is measured by benchmarks/bench_cli_startup.py, not here)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "numba", "scipy", "matplotlib", "pandas", "sklearn", "dask", "tqdm")

PROBE = """
import sys
from chaosmeas.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print("LOADED:" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize(
    "argv", [["--help"], ["analyse-file", "--help"], ["simulate", "--help"], ["map", "--help"]]
)
def test_help_imports_no_heavy_package(argv):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, "-c", PROBE.format(heavy=HEAVY), *argv],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    loaded = run.stdout.strip().splitlines()[-1]
    assert loaded == "LOADED:", (argv, loaded)
    assert "usage: chaosmeas" in run.stdout


def test_a_command_imports_its_own_module_only():
    """``chaosmeas simulate ...`` builds the parser of simulate alone: the other command
    modules (and what they import, map's settings) stay unloaded."""
    code = (
        "import sys\n"
        "from chaosmeas.cli import build_parser\n"
        "build_parser(['simulate', '--help-not-parsed'])\n"
        "print(sorted(m for m in sys.modules if m.startswith('chaosmeas.cli.')))\n"
        "print('chaosmeas.scale.maps' in sys.modules)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    modules, heavy = run.stdout.strip().splitlines()
    assert modules == "['chaosmeas.cli.arguments', 'chaosmeas.cli.simulate']"
    assert heavy == "False"
