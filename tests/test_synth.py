"""The committed synthetic set: exact regeneration, readable exports, earned labels, and the
analysis pipeline's verdicts against the labels (issue 4)."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from chaosmeas.datasets import synth
from chaosmeas.errors import InputError
from chaosmeas.io import read_series
from chaosmeas.sim.engine import simulate
from chaosmeas.sim.lyapunov import classify

DATA = Path(__file__).resolve().parents[1] / "data_synthetic"
MANIFEST = DATA / "manifest.csv"

pytestmark = pytest.mark.skipif(not MANIFEST.exists(), reason="data_synthetic/ not generated")


@pytest.fixture(scope="module")
def manifest():
    return synth.read_manifest(MANIFEST)


def _level(row) -> float:
    return float(row["noise_level"])


@pytest.mark.parametrize(
    ("name", "level", "fmt"),
    # model B's partly stuck phases follow every change of the engine's event location:
    # without it the committed set had drifted from the engine unnoticed (1e-6 at D = 0.1)
    [("henon_iaaft", 0.0, "csv"), ("beam_c_regular", 0.05, "wav"), ("model_b_D0.1", 0.0, "csv")],
)
def test_files_regenerate_byte_for_byte(name, level, fmt, manifest):
    fname = synth.file_name(synth.generators()[name], level, fmt)
    assert fname in {row["file"] for row in manifest}
    assert synth.generate(name, level, seed=0, size="small", fmt=fmt) == (DATA / fname).read_bytes()


def test_every_file_is_listed_and_readable_without_options(manifest):
    listed = {row["file"] for row in manifest}
    on_disk = {p.name for p in DATA.iterdir() if p.suffix in (".csv", ".wav")} - {"manifest.csv"}
    assert listed == on_disk
    for row in manifest:
        series = read_series(DATA / row["file"])
        assert len(series) == int(row["n_samples"])
        assert series.sampling_rate == pytest.approx(float(row["sampling_rate_hz"]), rel=1e-6)


def test_vibrometer_csv_layout_and_units(manifest):
    row = next(r for r in manifest if r["file"] == "beam_c_regular_noise00.csv")
    text = (DATA / row["file"]).read_text().splitlines()
    header = next(line for line in text if not line.startswith("#"))
    assert header == "time_s,displacement_um"
    assert any(line.startswith("# sample rate: 1000 Hz") for line in text)
    series = read_series(DATA / row["file"])
    assert series.unit == "um"
    # fringe counting: every value of the noise-free file is a multiple of 632.8 nm / 8
    steps = series.values / (0.6328 / 8)
    assert np.max(np.abs(steps - np.round(steps))) < 1e-3


def test_manifest_labels_follow_the_evidence(manifest):
    assert {row["label"] for row in manifest} <= set(synth.LABELS)
    generators = synth.generators()
    for row in manifest:
        kind = generators[row["generator"].split(":")[0]].kind
        if kind == "control":
            assert row["label"] == "noise"
        if kind in ("model", "structure"):
            # a period on the section, or an exponent with its uncertainty decides
            assert row["period"] or row["lambda1"], row["file"]
            verdict = classify(float(row["lambda1"]), float(row["lambda1_error"]))
            if row["label"] == "chaotic":
                assert not row["period"] and verdict == "chaotic", row["file"]
            if row["period"]:
                assert row["label"] == "regular"
                # a periodic orbit does not diverge: lambda1 is not above its uncertainty
                assert verdict != "chaotic", row["file"]
    levels = {_level(row) for row in manifest}
    assert levels == set(synth.NOISE_LEVELS)


def test_names_keep_their_promise(manifest):
    """A generator or scene named after a label carries that label (issue 14: the beam at
    the paper's chaotic setting is regular in this model, and its name says so)."""
    labels = {r["generator"].split(":")[0]: r["label"] for r in manifest}
    for name, label in labels.items():
        for word in ("chaotic", "regular"):
            if name.endswith(word) or f"_{word}_" in name:
                assert label == word, name
    assert labels["beam_c_fig15c_regular"] == "regular"
    assert "beam_c_chaotic" not in labels


@pytest.mark.parametrize(
    ("name", "label", "period"),
    [
        ("model_a_locked", "regular", 2),
        ("model_b_D0.1", "regular", 1),
        ("model_b_D0.04", "chaotic", None),
    ],
)
def test_labels_are_earned_afresh(name, label, period, manifest):
    """The label is earned again from the dynamics (a shorter exponent run than the
    set's 400 intervals) and agrees with the committed manifest."""
    evidence = synth.earn_label(synth.generators()[name], n_intervals=200)
    assert (evidence.label, evidence.period) == (label, period)
    assert {r["label"] for r in manifest if r["file"].startswith(name + "_noise")} == {label}
    assert (classify(evidence.lambda1, evidence.lambda1_error) == "chaotic") == (label == "chaotic")
    assert evidence.lambda1_unit == "per unit tau"


def test_section_period_of_a_mode_locked_orbit():
    """model A at u0 = 0.5, eta = 1.7 locks 2:1: the Poincaré section repeats after 2
    forcing periods, and a transient too short to settle finds no period yet."""
    generator = synth.generators()["model_a_locked"]
    model = generator.model()
    period, final = synth.section_period(model, generator.y0, generator.transient, 60)
    assert period == 2
    assert final.shape == (2,) and final[1] <= 1.0 + 1e-9
    assert synth.section_period(model, generator.y0, 0.0, 60)[0] != 2


def test_divergence_exponent_agrees_with_the_saltation_method():
    """Two-trajectory divergence (Benettin et al. 1980) and the saltation-matrix spectrum
    measure the same lambda1 of the periodic orbit of model A (eta = 1.7), each within
    the other's uncertainty (twice the standard error, floored at 1/duration)."""
    generator = synth.generators()["model_a_locked"]
    model = generator.model()
    warm = simulate(model, generator.y0, generator.transient, log_events=False)
    lam, err = synth.divergence_exponent(
        model, warm.final_y, warm.final_t, generator.lyapunov_interval, 60, n_blocks=6
    )
    reference, ref_err, _ = synth.largest_exponent(generator, 60)
    assert lam < -0.1 and reference < -0.1
    assert abs(lam - reference) <= err + ref_err
    assert err >= 1.0 / (60 * generator.lyapunov_interval)
    with pytest.raises(InputError):
        synth.divergence_exponent(model, warm.final_y, warm.final_t, 1.0, 3, n_blocks=10)


# ---------------------------------------------------------------------------------------
# the analysis pipeline on every file (one module-scoped run, two worker processes)


def _verdict(path: str) -> tuple[str, float | None]:
    from chaosmeas import analysis

    series = read_series(path)
    result = analysis.analyse(series.values, series.sampling_rate, analysis.AnalysisConfig())
    return result.verdict.label, result.dimension.value


@pytest.fixture(scope="module")
def verdicts(manifest):
    pytest.importorskip("chaosmeas.analysis")
    paths = [str(DATA / row["file"]) for row in manifest]
    workers = min(2, os.cpu_count() or 1)
    # spawn, not fork: a forked child of a process that already runs numba/BLAS threads
    # (pytest-xdist workers do) can die at start-up
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        results = list(pool.map(_verdict, paths, chunksize=2))
    return {row["file"]: result for row, result in zip(manifest, results)}


def _confusion(manifest, verdicts, rows=None) -> str:
    rows = manifest if rows is None else rows
    found = sorted({v for v, _ in verdicts.values()} | set(synth.LABELS))
    lines = ["label \\ verdict " + " ".join(f"{v:>9}" for v in found)]
    for label in synth.LABELS:
        counts = [
            sum(1 for r in rows if r["label"] == label and verdicts[r["file"]][0] == v)
            for v in found
        ]
        lines.append(f"{label:>15} " + " ".join(f"{c:>9}" for c in counts))
    return "\n".join(lines)


def test_analysis_verdicts_match_the_labels(manifest, verdicts):
    for level in synth.NOISE_LEVELS:
        rows = [r for r in manifest if _level(r) == level]
        print(f"\nnoise {100 * level:g} %\n" + _confusion(manifest, verdicts, rows))
    print("\nall files\n" + _confusion(manifest, verdicts))
    wrong = [
        (r["file"], r["label"], verdicts[r["file"]][0])
        for r in manifest
        if verdicts[r["file"]][0] != r["label"]
    ]
    print("mismatches:", wrong)
    controls = [r for r in manifest if r["label"] == "noise"]
    assert not [r["file"] for r in controls if verdicts[r["file"]][0] == "chaotic"]
    low_noise_wrong = [f for f, label, v in wrong if _level(_row(manifest, f)) <= 0.05]
    assert not low_noise_wrong
    assert 1 - len(wrong) / len(manifest) >= 0.95


def _row(manifest, fname):
    return next(r for r in manifest if r["file"] == fname)


def test_beam_regular_scene_is_regular_with_the_noise_free_dimension(verdicts):
    from chaosmeas import analysis

    scene = synth.load_structure_scene("beam_c_regular")
    clean = synth.measure_structure(scene, synth.SIZES["small"], 0.0, 0, ideal=True)
    reference = analysis.analyse(clean, scene.sampling_rate)
    for level in (0.0, 0.01, 0.05):
        label, d2 = verdicts[f"beam_c_regular_noise{round(100 * level):02d}.csv"]
        assert label == "regular"
        assert abs(d2 - reference.dimension.value) <= 0.2, (level, d2, reference.dimension.value)


def test_structure_files_record_the_scene_chain_with_their_own_noise():
    """One source of truth: a file's chain is the scene's, in the scene's order, except the
    white noise, which takes the file's level and seed (none at level 0)."""
    from chaosmeas.sim.measurement import LowPass, Sampling, WhiteNoise

    scene = synth.load_structure_scene("beam_c_regular")
    names = [e.name for e in scene.chain.effects]
    noisy = synth.file_chain(scene.chain, 0.05, 123)
    assert [e.name for e in noisy.effects] == names
    noise = next(e for e in noisy.effects if isinstance(e, WhiteNoise))
    assert (noise.relative_std, noise.seed) == (0.05, 123)
    clean = synth.file_chain(scene.chain, 0.0, 123)
    assert [e.name for e in clean.effects] == [n for n in names if n != "noise"]
    ideal = synth.file_chain(scene.chain, 0.05, 123, ideal=True)
    assert all(isinstance(e, LowPass | Sampling) for e in ideal.effects)
    # the manifest states the scene's chain, and the files' rate is its sampling rate
    parameters = synth.generators()["beam_c_regular"].parameters
    assert parameters["fs_hz"] == scene.sampling_rate
    assert parameters["lowpass_hz"] == next(
        e.cutoff for e in scene.chain.effects if isinstance(e, LowPass)
    )
