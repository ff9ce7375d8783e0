"""chaosmeas: regular, chaotic or noise? Analysis of measured vibration signals and an
event-driven simulator of the stick-slip oscillators of Popp & Stelter (1990)."""

import os

# The correlation sums' parallel kernels run on numba's OpenMP threading layer, whose idle
# threads spin-wait before they sleep: on a shared lab machine that is CPU taken from other
# work. Threads that wait passively, unless the user chose a policy (OpenMP reads it when
# numba first starts its threads). Henon 5e4 fixed-mass sum, 2 threads, median of 7 seeds,
# 4 alternating runs at load ~1.2: 0.313 s CPU with OpenMP's default, 0.296 s passive
# (wall 0.18-0.19 s both), 0.39 s with "active" (wall 0.18-0.23 s); one thread: 0.30 s.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from chaosmeas.errors import ChaosmeasError, InputError, SceneError, SimulationError

__version__ = "0.1.0"

__all__ = ["ChaosmeasError", "InputError", "SceneError", "SimulationError", "__version__"]
