"""Presets (chaosmeas.presets): ordered from fast to accurate, and really applied by the CLI.

Nothing is timed here: the measured errors and costs live in benchmarks/work_precision_*.
"""

import itertools
import math

import numpy as np
import pytest

from chaosmeas import presets
from chaosmeas.cli import main
from chaosmeas.errors import InputError

ORDER = ("fast", "default", "accurate")


def _cap(value):
    """None (no cap: all samples, all pairs) counts as infinitely many."""
    return math.inf if value is None else value


def test_analysis_presets_spend_more_from_fast_to_accurate():
    p = [presets.ANALYSIS_PRESETS[name] for name in ORDER]
    for cheap, dear in itertools.pairwise(p):
        assert _cap(cheap.max_samples) <= _cap(dear.max_samples)
        assert cheap.settings["n_radii"] <= dear.settings["n_radii"]
        # more pairs per radius (None: every pair, exactly)
        assert _cap(cheap.settings["pairs_per_radius"]) <= _cap(dear.settings["pairs_per_radius"])
        assert cheap.settings["n_surrogates"] <= dear.settings["n_surrogates"]
        # strictly more somewhere, or the two presets would be one
        assert (
            _cap(cheap.max_samples),
            cheap.settings["n_radii"],
            _cap(cheap.settings["pairs_per_radius"]),
            cheap.settings["n_surrogates"],
        ) != (
            _cap(dear.max_samples),
            dear.settings["n_radii"],
            _cap(dear.settings["pairs_per_radius"]),
            dear.settings["n_surrogates"],
        )


def test_simulation_presets_tighten_every_tolerance_from_fast_to_accurate():
    p = [presets.SIMULATION_PRESETS[name] for name in ORDER]
    for cheap, dear in itertools.pairwise(p):
        for key in ("rtol", "atol", "event_tol"):
            assert dear.settings[key] < cheap.settings[key]


def test_rank_test_of_each_preset_can_reach_its_significance():
    # a one-sided rank test with n surrogates cannot give p below 1/(n + 1)
    for preset in presets.ANALYSIS_PRESETS.values():
        assert 1.0 / (preset.settings["n_surrogates"] + 1) <= 0.05


def test_presets_build_valid_configs_and_keep_other_settings():
    from chaosmeas.analysis import AnalysisConfig
    from chaosmeas.sim.engine import IntegratorOptions

    base = AnalysisConfig(max_dim=7, seed=5)
    for name in ORDER:
        config = presets.analysis_config(name, base)
        assert (config.max_dim, config.seed) == (7, 5)
        for key, value in presets.ANALYSIS_PRESETS[name].settings.items():
            assert getattr(config, key) == value
        options = presets.integrator_options(name, IntegratorOptions(max_events=123))
        assert options.max_events == 123
        assert options.rtol == presets.SIMULATION_PRESETS[name].settings["rtol"]


def test_default_preset_is_exactly_the_pipeline_default():
    from chaosmeas.analysis import AnalysisConfig
    from chaosmeas.sim.engine import IntegratorOptions

    assert presets.analysis_config("default") == AnalysisConfig()
    assert presets.integrator_options("default") == IntegratorOptions()


def test_unknown_preset_is_refused_with_the_choices():
    with pytest.raises(InputError, match="fast, default, accurate"):
        presets.analysis_config("quick")
    with pytest.raises(InputError, match="fast, default, accurate"):
        presets.integrator_options("precise")


# --------------------------------------------------------------------------------------
# the CLI passes the preset on to the pipeline


def _henon_csv(tmp_path, n):
    from chaosmeas.datasets.reference_systems import henon

    path = tmp_path / "henon.csv"
    np.savetxt(path, henon(n, seed=1)[:, 0], header="x", comments="")
    return path


def test_analyse_file_preset_reaches_analyse(tmp_path, monkeypatch):
    import chaosmeas.analysis.pipeline as pipeline

    seen = {}

    def fake_analyse(values, sampling_rate=None, config=None, progress=None):
        seen["config"] = config
        seen["n"] = len(values)
        # stop before the report: an InputError ends the command with exit code 2
        raise InputError("captured")

    monkeypatch.setattr(pipeline, "analyse", fake_analyse)
    path = _henon_csv(tmp_path, 12_000)
    fast = presets.ANALYSIS_PRESETS["fast"]
    assert main(["analyse-file", str(path), "--quiet", "--max-dim", "6", "--preset", "fast"]) == 2
    config = seen["config"]
    assert config.max_dim == 6
    assert config.n_radii == fast.settings["n_radii"]
    assert config.pairs_per_radius == fast.settings["pairs_per_radius"]
    assert config.n_surrogates == fast.settings["n_surrogates"]
    # the fast preset reads only the first max_samples samples
    assert seen["n"] == min(12_000, fast.max_samples)

    assert main(["analyse-file", str(path), "--quiet", "--preset", "accurate"]) == 2
    assert seen["config"].pairs_per_radius is None
    assert seen["n"] == 12_000

    # an explicit --max-samples wins over the preset's cap
    argv = ["analyse-file", str(path), "--quiet", "--preset", "fast", "--max-samples", "11000"]
    assert main(argv) == 2
    assert seen["n"] == 11_000


def test_simulate_preset_and_rtol_reach_the_engine(tmp_path, monkeypatch):
    # chaosmeas simulate runs the engine through the one protocol (chaosmeas.sim.protocols)
    import chaosmeas.sim.protocols as protocols

    real = protocols.simulate
    seen = []

    def spy(*args, options=None, **kwargs):
        seen.append(options)
        return real(*args, options=options, **kwargs)

    monkeypatch.setattr(protocols, "simulate", spy)
    assert main(["simulate", "model_a", "--duration", "5", "--preset", "fast"]) == 0
    assert seen[-1].rtol == presets.SIMULATION_PRESETS["fast"].settings["rtol"]
    assert seen[-1].event_tol == presets.SIMULATION_PRESETS["fast"].settings["event_tol"]
    assert (
        main(["simulate", "model_a", "--duration", "5", "--preset", "fast", "--rtol", "1e-8"]) == 0
    )
    assert seen[-1].rtol == 1e-8 and seen[-1].atol == 1e-10
    assert main(["simulate", "model_a", "--duration", "5", "--rtol", "2"]) == 2


def test_bifurcation_preset_reaches_the_sweep(tmp_path, monkeypatch):
    import chaosmeas.sim.sweep as sweep

    seen = []
    real = sweep.sweep_scenes  # what chaosmeas bifurcation runs (one scene per value)

    def spy(*args, options=None, **kwargs):
        seen.append(options)
        return real(*args, options=options, **kwargs)

    monkeypatch.setattr(sweep, "sweep_scenes", spy)
    out = tmp_path / "points.csv"
    code = main(
        ["bifurcation", "model_a", "--param", "eta", "--values", "1.5,2.3", "--transient", "5",
         "--points", "4", "--out", str(out), "--preset", "accurate"]
    )  # fmt: skip
    assert code == 0
    assert seen[-1].rtol == presets.SIMULATION_PRESETS["accurate"].settings["rtol"]
