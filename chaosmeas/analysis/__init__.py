"""The measured side: file -> Series -> delay -> embedding -> correlation sums ->
dimension -> verdict -> report, one module per stage (see the README's layout).

``from chaosmeas.analysis import analyse`` keeps working; the names below are loaded on
first use so that importing a light module of this package (``presets``, ``verdict``) does
not compile the numba kernels of the heavy ones.
"""

from __future__ import annotations

import importlib
from typing import Any

_PIPELINE_NAMES = ("Analysis", "AnalysisConfig", "analyse", "minimum_samples")

__all__ = list(_PIPELINE_NAMES)


def __getattr__(name: str) -> Any:
    if name in _PIPELINE_NAMES:
        return getattr(importlib.import_module("chaosmeas.analysis.pipeline"), name)
    raise AttributeError(f"module 'chaosmeas.analysis' has no attribute {name!r}")
