"""Scene files (chaosmeas.sim.scene): what they accept, what they switch on, what they refuse."""

import math
import os
import re

import numpy as np
import pytest
from conftest import bundled_scene_text
from hypothesis import given, settings
from hypothesis import strategies as st

from chaosmeas.errors import InputError, SceneError
from chaosmeas.sim.measurement import LowPass, Quantisation, Sampling, WhiteNoise
from chaosmeas.sim.scene import bundled_scenes, load_scene, loads_scene, parse_assignment


def test_issue_example_is_model_a_with_forcing(model_a_toml):
    scene = loads_scene(model_a_toml)
    assert scene.model_name == "A" and scene.is_forced
    model = scene.build_model()
    assert model.forced and model.eta == 2.1
    assert model.forcing[0] == 0.5
    assert model.friction.lam == 1.42 and model.friction.mu1 == 0.1
    assert np.array_equal(scene.y0, [0.0, 1.0])
    assert scene.stick_velocity == 1.0
    # the Poincare section of a forced scene is stroboscopic, never an event section
    assert scene.simulation.section_phase is not None and scene.simulation.section_mass is None


def test_model_b_scene_builds_two_masses_with_its_damping(model_b_toml):
    scene = loads_scene(model_b_toml)
    model = scene.build_model()
    assert model.n_dof == 2 and not model.forced
    assert scene.state_names == ("x1", "x2", "x3", "x4")
    # D enters the damping matrix, no other damping is invented
    assert np.allclose(model.damping, 2 * 0.1 * np.array([[2.0, -1.0], [-1.0, 1.0]]))
    # autonomous: sectioned at the stick->slip transitions of mass 2 by default
    assert scene.simulation.section_mass == 2 and scene.simulation.section_phase is None


def test_without_excitation_or_damping_nothing_is_added(model_a_toml, violin_toml, edit):
    scene = loads_scene(edit(model_a_toml, "[excitation]\nu0 = 0.5\neta = 2.1\n", ""))
    model = scene.build_model()
    assert not scene.is_forced
    assert model.forcing is None and model.eta is None
    assert np.all(model.damping == 0.0)
    violin = loads_scene(violin_toml).build_model()
    assert violin.forcing is None and np.all(violin.damping == 0.0)


def test_damping_table_switches_on_viscous_damping(violin_toml):
    scene = loads_scene(violin_toml + "[damping]\nratio = 0.05\n")
    assert scene.build_model().damping[0, 0] == pytest.approx(0.1)


@pytest.mark.parametrize("name", bundled_scenes())
def test_every_bundled_scene_loads_builds_and_cites_a_figure(name):
    scene = load_scene(name)
    model = scene.build_model()
    assert model.state_names == scene.state_names
    text = (
        __import__("importlib.resources").resources.files("chaosmeas") / "scenes" / f"{name}.toml"
    ).read_text()
    first_comment = text.splitlines()[0]
    assert first_comment.startswith("#") and re.search(r"[Ff]igure \d", first_comment)


def test_bundled_scenes_match_the_brief():
    names = set(bundled_scenes())
    assert {
        "fig3c_law1_violin",
        "fig3d_steep_violin",
        "fig5a_harmonic",
        "fig5b_relaxation",
        "model_a",
        "model_a_chaotic",
        "model_b",
    } <= names
    assert load_scene("model_a").tables["excitation"]["eta"] == 2.1
    assert load_scene("model_a_chaotic").tables["excitation"]["eta"] == 2.1625
    b = load_scene("model_b").tables["parameters"]
    assert (b["D"], b["kappa"], b["gamma"], b["delta"]) == (0.1, 2.0, 2.5, 1.0)


def _delta_over_v(name):
    scene = load_scene(name)
    f, p = scene.tables["friction"], scene.tables["parameters"]
    delta = (f["mu0"] - f["mu"]) * p["FN_over_c"]
    return delta / (p["v0"] / p["omega0"])


def test_figure5_scenes_are_on_the_two_sides_of_the_limit():
    # eqs. (6)-(8): Delta = (mu0 - mu) F_N / c against the velocity scale v0 / omega0
    assert _delta_over_v("fig5a_harmonic") < 0.02
    assert _delta_over_v("fig5b_relaxation") >= 50


def test_fig3d_scene_is_on_the_falling_branch_at_the_belt_speed():
    # self-excitation needs d mu/d|v_r| < 0 at |v_r| = v0 (negative damping)
    scene = load_scene("fig3d_steep_violin")
    f, v0 = scene.tables["friction"], scene.tables["parameters"]["v0"]
    slope = -(f["mu0"] - f["mu1"]) * f["lambda"] / (1 + f["lambda"] * v0) ** 2
    slope += 2 * f["alpha"] * v0
    assert slope < 0


def test_load_scene_from_a_path(tmp_path, model_a_toml):
    path = tmp_path / "mine.toml"
    path.write_text(model_a_toml)
    scene = load_scene(path)
    assert scene.source == str(path)
    assert load_scene(str(path)).tables == scene.tables


# ---- overrides ------------------------------------------------------------------------
def test_overrides_by_bare_and_dotted_name(model_a_toml):
    scene = loads_scene(model_a_toml)
    new = scene.with_overrides({"eta": 2.2, "excitation.u0": 0.3, "lambda": 2.0})
    assert new.build_model().eta == 2.2
    assert new.tables["excitation"]["u0"] == 0.3
    assert new.build_friction().lam == 2.0
    # the original is untouched
    assert scene.tables["excitation"]["eta"] == 2.1
    assert scene.resolve("eta") == "excitation.eta"
    assert scene.value("FN_over_c") == 10.0


def test_overrides_are_validated_like_the_file(model_a_toml):
    scene = loads_scene(model_a_toml)
    with pytest.raises(SceneError, match=r"excitation\.eta"):
        scene.with_overrides({"eta": -1.0})
    with pytest.raises(SceneError, match="below the kinetic level"):
        scene.with_overrides({"mu0": 0.05})


def test_override_of_a_name_the_model_lacks_names_it(model_a_toml, model_b_toml):
    with pytest.raises(SceneError, match="no parameter 'D'"):
        loads_scene(model_a_toml).with_overrides({"D": 0.1})
    with pytest.raises(SceneError, match="did you mean 'eta'"):
        loads_scene(model_a_toml).with_overrides({"etta": 2.0})
    # model B has no excitation at all
    with pytest.raises(SceneError, match="excitation"):
        loads_scene(model_b_toml).with_overrides({"excitation.eta": 2.0})


def test_override_may_add_an_accepted_table_but_not_half_of_one(violin_toml):
    autonomous = loads_scene(violin_toml.replace('"violin"', '"A"'))
    damped = autonomous.with_overrides({"damping.ratio": 0.02})
    assert damped.build_model().damping[0, 0] == pytest.approx(0.04)
    with pytest.raises(SceneError, match="missing key 'u0'"):
        autonomous.with_overrides({"eta": 2.0})


def test_ambiguous_bare_name_asks_for_the_table(model_a_toml):
    scene = loads_scene(model_a_toml + "[simulation]\nsample_rate = 20.0\n")
    rate_in_two_places = loads_scene(
        model_a_toml
        + "[simulation]\nsample_rate = 40.0\n[measurement]\nquantity = 'x1'\n"
        + "[[measurement.chain]]\neffect = 'sampling'\nrate = 10.0\n"
    )
    assert scene.with_overrides({"sample_rate": 50.0}).simulation.sample_rate == 50.0
    assert rate_in_two_places.resolve("sample_rate") == "simulation.sample_rate"
    both = loads_scene(model_a_toml + "[integrator]\nrtol = 1e-9\n")
    assert both.with_overrides({"rtol": 1e-8}).integrator["rtol"] == 1e-8


def test_parse_assignment_reads_toml_values():
    assert parse_assignment("eta=2.2") == ("eta", 2.2)
    assert parse_assignment(" excitation.u0 = 3 ") == ("excitation.u0", 3)
    with pytest.raises(InputError, match="NAME=VALUE"):
        parse_assignment("eta")


# ---- refusals ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("eta = 2.1", "etta = 2.1", r"unknown key 'etta' in \[excitation\]; did you mean 'eta'"),
        ("[excitation]", "[excitaton]", r"unknown key 'excitaton'.*did you mean 'excitation'"),
        ("lambda = 1.42", "lamda = 1.42", r"did you mean 'lambda'"),
        ('law = "II"', 'law = "2"', r"friction\.law"),
        ('model = "A"', 'model = "a"', r"did you mean 'A'"),
        ("FN_over_c = 10.0\n", "", r"missing key 'FN_over_c' in \[parameters\]"),
        ("u0 = 0.5\n", "", r"missing key 'u0' in \[excitation\]"),
        ("x2 = 1.0\n", "", r"missing key 'x2' in \[initial\]"),
        ("FN_over_c = 10.0", "FN_over_c = -10.0", r"parameters\.FN_over_c = -10.0.*>= 0"),
        ("omega0 = 1.0", "omega0 = 0.0", r"parameters\.omega0"),
        ("mu0 = 0.4", "mu0 = 0.05", r"friction\.mu0 = 0\.05 is below the kinetic level"),
        ("alpha = 0.01", "alpha = -0.01", r"friction\.alpha"),
        ("eta = 2.1", "eta = 0.0", r"excitation\.eta = 0\.0.*> 0"),
        ("eta = 2.1", "eta = nan", r"excitation\.eta = nan is not finite"),
        ("u0 = 0.5", "u0 = inf", r"excitation\.u0 = inf is not finite"),
        ("eta = 2.1", 'eta = "fast"', r"excitation\.eta must be a number"),
        ("eta = 2.1", "eta = true", r"excitation\.eta must be a number"),
        ("x1 = 0.0", "x1 = [0.0]", r"initial\.x1 must be a number"),
        ("v0 = 1.0", "v0 = 1.0\n[parameters.sub]\nk = 1", r"unknown key 'sub' in \[parameters\]"),
    ],
)
def test_bad_model_a_scenes_name_the_key(old, new, message, model_a_toml, edit):
    with pytest.raises(SceneError, match=message):
        loads_scene(edit(model_a_toml, old, new))


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("gamma = 2.5", "gamma = -2.5", r"parameters\.gamma = -2\.5 is impossible.*mass ratio"),
        ("kappa = 2.0", "kappa = -1.0", r"parameters\.kappa.*stiffness ratio"),
        ("D = 0.1", "D = -0.1", r"parameters\.D"),
        ("FN2_over_c2 = 20.0", "FN2_over_c2 = -1.0", r"parameters\.FN2_over_c2"),
        ("x4 = 1.0\n", "", r"missing key 'x4'"),
        ("D = 0.1\n", "", r"missing key 'D'"),
    ],
)
def test_bad_model_b_scenes_name_the_key(old, new, message, model_b_toml, edit):
    with pytest.raises(SceneError, match=message):
        loads_scene(edit(model_b_toml, old, new))


def test_tables_a_model_does_not_have_are_refused_with_the_reason(model_b_toml, violin_toml):
    with pytest.raises(SceneError, match='model = "A"'):
        loads_scene(violin_toml + "[excitation]\nu0 = 0.5\neta = 2.0\n")
    with pytest.raises(SceneError, match="parameter D"):
        loads_scene(model_b_toml + "[damping]\nratio = 0.1\n")
    with pytest.raises(SceneError, match=r"damping\.ratio"):
        loads_scene(violin_toml + "[damping]\nratio = -0.1\n")
    with pytest.raises(SceneError, match=r"missing table \[friction\]"):
        loads_scene(
            violin_toml.split("[friction]")[0]
            + "[parameters]"
            + violin_toml.split("[parameters]")[1]
        )


def test_section_settings_must_fit_the_scene(model_a_toml, model_b_toml, violin_toml):
    with pytest.raises(SceneError, match="section_phase"):
        loads_scene(violin_toml + "[simulation]\nsection_phase = 0.5\n")
    with pytest.raises(SceneError, match="section_mass"):
        loads_scene(model_a_toml + "[simulation]\nsection_mass = 1\n")
    with pytest.raises(SceneError, match="masses 1 and 2"):
        loads_scene(model_b_toml + "[simulation]\nsection_mass = 3\n")


def test_numerical_defaults_only_and_documented_units(model_a_toml):
    scene = loads_scene(model_a_toml)
    # 50 natural periods of the non-dimensional time tau, in which the period is 2 pi
    assert scene.simulation.duration == pytest.approx(50 * 2 * math.pi)
    assert scene.simulation.transient == 0.0
    assert scene.integrator == {}
    assert scene.measurement is None


def test_not_toml_and_not_found(tmp_path):
    with pytest.raises(SceneError, match="not valid TOML"):
        loads_scene("model = A\n[friction")
    with pytest.raises(SceneError, match="did you mean 'model_a'"):
        load_scene("modela")
    with pytest.raises(SceneError, match="directory"):
        load_scene(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe\x00junk")
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(bad)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads everything")
def test_unreadable_scene(tmp_path, model_a_toml):
    path = tmp_path / "locked.toml"
    path.write_text(model_a_toml)
    path.chmod(0)
    with pytest.raises(SceneError, match="not readable"):
        load_scene(path)


# ---- the measurement chain as written in a scene ---------------------------------------
CHAIN = """
[simulation]
sample_rate = 100.0
[measurement]
quantity = "x1"
[[measurement.chain]]
effect = "lowpass"
cutoff = 5.0
order = 4
[[measurement.chain]]
effect = "sampling"
rate = 20.0
[[measurement.chain]]
effect = "noise"
std = 1e-3
seed = 7
[[measurement.chain]]
effect = "quantisation"
step = 7.91e-8
"""


def test_measurement_chain_keeps_the_listed_order(model_a_toml):
    chain = loads_scene(model_a_toml + CHAIN).measurement
    assert chain.quantity == "x1"
    assert chain.effects == (
        LowPass(cutoff=5.0, order=4),
        Sampling(rate=20.0),
        WhiteNoise(seed=7, std=1e-3),
        Quantisation(step=7.91e-8),
    )


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('quantity = "x1"', 'quantity = "x3"', r"neither a state nor an observable of model A"),
        ('effect = "noise"', 'effect = "nosie"', r"did you mean 'noise'"),
        ('effect = "quantisation"', 'effect = "quantization"', r"did you mean 'quantisation'"),
        ("seed = 7\n", "", r"missing key 'seed'"),
        ("std = 1e-3", "std = 1e-3\nrelative_std = 0.1", r"exactly one of std"),
        ("order = 4\n", "", r"missing key 'order'"),
        ("cutoff = 5.0", "cutoff = 60.0", r"Nyquist frequency 50"),
        ("rate = 20.0", "rate = 200.0", r"exceeds the rate 100"),
        ("step = 7.91e-8", "stp = 7.91e-8", r"did you mean 'step'"),
    ],
)
def test_bad_measurement_chains_name_the_entry(old, new, message, model_a_toml, edit):
    with pytest.raises(SceneError, match=message):
        loads_scene(model_a_toml + edit(CHAIN, old, new))


def test_lowpass_after_sampling_is_checked_against_the_new_rate(model_a_toml):
    chain = CHAIN.replace("cutoff = 5.0", "cutoff = 12.0")
    # moving the filter behind the 20 Hz sampling puts 12 Hz above the Nyquist frequency
    lowpass_block = '[[measurement.chain]]\neffect = "lowpass"\ncutoff = 12.0\norder = 4\n'
    reordered = chain.replace(lowpass_block, "") + lowpass_block
    loads_scene(model_a_toml + chain)
    with pytest.raises(SceneError, match=r"chain\[4\].*Nyquist frequency 10"):
        loads_scene(model_a_toml + reordered)


# ---- fuzz: the parser either builds a scene or raises SceneError ------------------------
_lines = bundled_scene_text("model_a").splitlines()


@settings(max_examples=150, deadline=None)
@given(
    drop=st.sets(st.integers(0, len(_lines) - 1), max_size=4),
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(10**20), 10**20),
        st.text(max_size=5),
        st.booleans(),
    ),
    target=st.integers(0, len(_lines) - 1),
)
def test_parser_builds_or_refuses_cleanly(drop, value, target):
    lines = [line for i, line in enumerate(_lines) if i not in drop]
    if target < len(lines) and "=" in lines[target]:
        key = lines[target].split("=")[0].strip()
        lines[target] = f"{key} = {value!r}".replace("'", '"')
    try:
        scene = loads_scene("\n".join(lines))
    except SceneError:
        return
    scene.build_model()


# ---- the measured quantity: a state, or an observable the model offers -----------------
def _structure_text(name):
    from importlib import resources

    return (resources.files("chaosmeas") / "scenes" / f"{name}.toml").read_text()


def _beam_at(x_m):
    text = _structure_text("beam_c_regular")
    return loads_scene(text.replace("x_m = 0.40", f"x_m = {x_m!r}"))


def test_beam_deflection_at_the_tip_is_the_mass_normalised_mode_sum():
    """Free end of a cantilever: |W_n(1)| = 2 for every mode (int W^2 = 1), so with
    phi_n = W_n / sqrt(m) a unit modal coordinate deflects the tip by 2 / sqrt(m)."""
    scene = _beam_at(0.5)
    model = scene.build_model()
    p = model.parameters
    mass = p["density"] * p["width"] * p["thickness"] * p["length"]
    observable = scene.observable(model)
    assert observable.unit == "m"
    for mode in range(3):
        y = np.zeros((1, 6))
        y[0, 2 * mode] = 1.0
        assert abs(observable.evaluate(y)[0]) == pytest.approx(2 / math.sqrt(mass), rel=1e-9)
    # velocities are not deflection
    assert observable.evaluate(np.array([[0, 1.0, 0, 1.0, 0, 1.0]]))[0] == 0.0


def test_deflection_vanishes_towards_the_clamp():
    """W(xi) ~ xi^2 near the clamp: halving x_m near it quarters the deflection."""
    y = np.array([[1e-3, 0, 2e-4, 0, -1e-4, 0]])
    z = [_beam_at(x).observable().evaluate(y)[0] for x in (2e-4, 1e-4)]
    assert z[0] / z[1] == pytest.approx(4.0, rel=1e-3)


def test_plate_deflection_follows_cos_n_theta():
    text = _structure_text("plate_d_rim")
    scene = loads_scene(text)
    model = scene.build_model()
    base = scene.observable(model)
    turned = loads_scene(text.replace("theta_m = 0.0", f"theta_m = {math.pi!r}")).observable(model)
    from chaosmeas.sim.models.continuous import Plate, plate_modes

    modes = plate_modes(Plate())[:4]
    for i, mode in enumerate(modes):
        y = np.zeros((1, 8))
        y[0, 2 * i] = 1.0
        # a mode with n nodal diameters changes sign n times around the plate
        assert turned.evaluate(y)[0] == pytest.approx(
            (-1) ** mode.n * base.evaluate(y)[0], rel=1e-9, abs=1e-15
        )


@pytest.mark.parametrize(
    ("name", "old", "new", "message"),
    [
        ("beam_c_regular", "x_m = 0.40", "", "missing key 'x_m'"),
        ("beam_c_regular", "x_m = 0.40", "x_n = 0.40", "did you mean 'x_m'"),
        ("beam_c_regular", '"deflection"', '"deflexion"', "did you mean 'deflection'"),
        ("beam_c_regular", '"deflection"\nx_m = 0.40', '"q1"\nx_m = 0.40', "unknown key 'x_m'"),
        ("plate_d_rim", "theta_m = 0.0", "", "missing key 'theta_m'"),
    ],
)
def test_observable_positions_must_be_named(name, old, new, message):
    text = _structure_text(name)
    assert old in text
    with pytest.raises(SceneError, match=message):
        loads_scene(text.replace(old, new, 1))


def test_a_spot_off_the_structure_is_refused_when_resolved():
    with pytest.raises(InputError, match="measurement_position"):
        _beam_at(0.7).observable()
    plate = _structure_text("plate_d_rim").replace("r_m = 0.135", "r_m = 0.2")
    with pytest.raises(InputError, match="between the hub"):
        loads_scene(plate).observable()


def test_model_a_offers_no_deflection(model_a_toml):
    text = model_a_toml + '[measurement]\nquantity = "deflection"\n'
    with pytest.raises(SceneError, match=r"measurable: x1, x2"):
        loads_scene(text)


def test_stiff_message_advice_works_through_the_scene():
    """The stiff-scene message says to raise the integrator option stiff_ratio: a scene
    takes it (and stiff_steps) in [integrator] or as an override, and then the run that
    was stopped goes on (model B with gamma = 1e-6 stops near t = 1.6 by default)."""
    from chaosmeas.sim.engine import simulate

    stiff = load_scene("model_b").with_overrides({"gamma": 1e-6})
    model, y0 = stiff.build_model(), stiff.y0
    with pytest.raises(InputError, match=r"stiff scene.*stiff_ratio \(now 100000\)"):
        simulate(model, y0, 3.0, options=stiff.integrator_options(), log_events=False)
    relaxed = stiff.with_overrides({"stiff_ratio": 1e9, "stiff_steps": 5000})
    assert relaxed.integrator == {"stiff_ratio": 1e9, "stiff_steps": 5000}
    run = simulate(model, y0, 3.0, options=relaxed.integrator_options(), log_events=False)
    assert run.final_t == 3.0
    table = "[integrator]\nstiff_ratio = 1e12\nstiff_steps = 10\n"
    options = loads_scene(bundled_scene_text("model_b") + table).integrator_options()
    assert options.stiff_ratio == 1e12 and options.stiff_steps == 10
