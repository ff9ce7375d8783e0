"""Shared fixtures: the scene texts the tests edit, read from the bundled scenes (one copy
of each parameter set: chaosmeas/scenes/*.toml), and an editor that checks its target."""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources

import pytest


def bundled_scene_text(name: str) -> str:
    """The TOML text of a bundled scene without its comment and title lines (so that an
    edit of "D = 0.1" meets the parameter, not the title that quotes it)."""
    text = resources.files("chaosmeas").joinpath("scenes", f"{name}.toml").read_text("utf-8")
    return "".join(
        line for line in text.splitlines(keepends=True) if not line.startswith(("#", "title ="))
    )


@pytest.fixture
def model_a_toml() -> str:
    """Model A at the paper's defaults (eq. 9, law II, u0 = 0.5, eta = 2.1): issue 2's
    example scene."""
    return bundled_scene_text("model_a")


@pytest.fixture
def model_b_toml() -> str:
    """Model B, D = 0.1 (eq. 11, figure 11)."""
    return bundled_scene_text("model_b")


@pytest.fixture
def violin_toml() -> str:
    """The violin model with law I, mu0 = 0.4, mu = 0.23 (figure 3c)."""
    return bundled_scene_text("fig3c_law1_violin")


@pytest.fixture
def edit() -> Callable[[str, str, str], str]:
    """``edit(text, old, new)``: ``text`` with the first ``old`` replaced (which must be
    there: an edit that misses would test the unedited scene)."""

    def replace(text: str, old: str, new: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)

    return replace
