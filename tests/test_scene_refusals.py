"""Scene refusals of issue 7 not covered by tests/test_scene.py: each physically impossible
or misspelt entry is a SceneError that names the key, and parameter sweeps refuse names
the model does not have."""

import sys
from pathlib import Path

import pytest
from hypothesis import given, settings

from chaosmeas.errors import SceneError
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_a, model_b
from chaosmeas.sim.models.registry import replace_parameter
from chaosmeas.sim.scene import load_scene, loads_scene


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("mu = 0.23", "mu = 0.5", r"friction\.mu0 = 0\.4 is below the kinetic level friction\.mu"),
        ("mu = 0.23", "mu = -0.1", r"friction\.mu = -0\.1 is impossible"),
        ("mu = 0.23", "mu1 = 0.23", r"unknown key 'mu1' in \[friction\].*did you mean 'mu'"),
        ("v0 = 1.0", "v0 = -1.0", r"parameters\.v0 = -1\.0 is impossible.*> 0"),
        ("FN_over_c = 10.0", "FN_over_c = -0.5", r"parameters\.FN_over_c = -0\.5"),
        ("omega0 = 1.0", "omega0 = -2.0", r"parameters\.omega0 = -2\.0"),
        ("omega0 = 1.0", "omga0 = 1.0", r"did you mean 'omega0'"),
        ("x2 = 1.0", "x2 = 1.0\n[integrator]\nrtol = 0.0", r"integrator\.rtol = 0\.0"),
        (
            "x2 = 1.0",
            "x2 = 1.0\n[integrator]\nmax_steps = 1.5",
            r"integrator\.max_steps must be an integer",
        ),
        ("x2 = 1.0", "x2 = 1.0\n[integrator]\nrtoll = 1e-9", r"did you mean 'rtol'"),
        (
            "x2 = 1.0",
            "x2 = 1.0\n[integrator]\nstiff_ratio = 0.0",
            r"integrator\.stiff_ratio = 0\.0",
        ),
        ("x2 = 1.0", "x2 = 1.0\n[integrator]\nstiff_steps = 0", r"integrator\.stiff_steps = 0"),
        ("x2 = 1.0", "x2 = 1.0\n[simulation]\ntransient = -1.0", r"simulation\.transient = -1\.0"),
        ("x2 = 1.0", "x2 = 1.0\n[simulation]\nduration = 0.0", r"simulation\.duration = 0\.0"),
        ("x2 = 1.0", "x2 = 1.0\n[damping]\nratio = -0.05", r"damping\.ratio = -0\.05"),
    ],
)
def test_violin_law_i_refusals_name_the_key(old, new, message, violin_toml):
    assert old in violin_toml
    with pytest.raises(SceneError, match=message):
        loads_scene(violin_toml.replace(old, new, 1))


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("lambda", -1.0, r"friction\.lambda = -1\.0 is impossible"),
        ("mu1", 0.5, r"below the kinetic level friction\.mu1"),
    ],
)
def test_law_ii_refusals(key, value, message):
    scene = load_scene("model_a")
    with pytest.raises(SceneError, match=message):
        scene.with_overrides({f"friction.{key}": value})


def test_structure_scene_with_negative_load_is_refused():
    scene = load_scene("beam_c_regular")
    with pytest.raises(SceneError, match=r"parameters\.FN = -1\.0"):
        scene.with_overrides({"parameters.FN": -1.0})


def test_sweep_over_a_parameter_the_model_lacks_names_it():
    a = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    with pytest.raises(SceneError, match="unknown parameter 'D' for model A"):
        replace_parameter(a, "D", 0.1)
    b = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    with pytest.raises(SceneError, match="unknown parameter 'eta' for model B"):
        replace_parameter(b, "eta", 2.0)
    with pytest.raises(SceneError, match="does not belong to friction law LawII"):
        replace_parameter(b, "mu", 0.2)
    # a swept value is validated like the scene: negative mass ratio
    with pytest.raises(SceneError, match="'gamma'"):
        replace_parameter(b, "gamma", -1.0)


# ---- the fuzz generators of tests/fuzz/fuzz_scenes.py, briefly, on every run --------------
sys.path.insert(0, str(Path(__file__).resolve().parent / "fuzz"))
import fuzz_scenes  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(fuzz_scenes.mutated_texts())
def test_mutated_bundled_scenes_build_or_raise_scene_error(text):
    fuzz_scenes.check_text(text)


@settings(max_examples=60, deadline=None)
@given(fuzz_scenes.dicts)
def test_generated_scene_dicts_build_or_raise_scene_error(raw):
    fuzz_scenes.check_dict(raw)
