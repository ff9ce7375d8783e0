"""The package asks OpenMP for passively waiting threads unless the user chose a policy
(chaosmeas/__init__.py: idle threads of the correlation sums' parallel kernels do not spin)."""

import os
import subprocess
import sys

import pytest

PROBE = "import os, chaosmeas; print(os.environ.get('OMP_WAIT_POLICY'))"


@pytest.mark.parametrize(("given", "seen"), [(None, "PASSIVE"), ("active", "active")])
def test_openmp_waits_passively_unless_the_user_chose(given, seen):
    env = dict(os.environ)
    env.pop("OMP_WAIT_POLICY", None)
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == seen
