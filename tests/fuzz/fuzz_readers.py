"""Fuzz the file readers: any bytes give a Series or an InputError, never anything else.

Runs under atheris (coverage-guided, ``pip install atheris``) when it is installed, else
under hypothesis at a high example count. The generators are the ones of
``tests/test_io_properties.py``; see ``tests/fuzz/README.md``.

    python tests/fuzz/fuzz_readers.py --examples 20000          # hypothesis
    (CSV text, raw bytes, WAV, and damaged TDMS/UFF58/MAT/HDF5/FLAC/gzip-CSV files)
    python tests/fuzz/fuzz_readers.py --atheris -atheris_runs=200000
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from test_io_formats_fuzz import SUFFIXES, check_damaged, lab_seeds
from test_io_properties import check_reader, csv_texts, wav_bytes


def run_hypothesis(examples: int, seed: int | None) -> None:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as hypothesis_seed
    from hypothesis import strategies as st

    workdir = Path(tempfile.mkdtemp(prefix="chaosmeas-fuzz-"))
    fuzz_settings = settings(
        max_examples=examples,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )

    @fuzz_settings
    @given(text=csv_texts(), options=st.sampled_from([{}, {"fill": "drop"}, {"resample": True}]))
    def csv_case(text, options):
        path = workdir / "case.csv"
        path.write_text(text, encoding="utf-8")
        check_reader(path, **options)

    @fuzz_settings
    @given(data=st.binary(max_size=4000))
    def bytes_case(data):
        path = workdir / "case.dat"
        path.write_bytes(data)
        check_reader(path)

    @fuzz_settings
    @given(data=wav_bytes(), channel=st.sampled_from([None, 0, 1, "left", 9]))
    def wav_case(data, channel):
        path = workdir / "case.wav"
        path.write_bytes(data)
        check_reader(path, channel=channel)

    seeds = lab_seeds(workdir)

    @fuzz_settings
    @given(
        suffix=st.sampled_from([s for s in SUFFIXES if s in seeds]),
        edits=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=8),
        cut=st.one_of(st.none(), st.floats(0, 1)),
    )
    def lab_case(suffix, edits, cut):
        check_damaged(workdir / f"case.{suffix}", seeds[suffix], edits, cut)

    for case in (csv_case, bytes_case, wav_case, lab_case):
        if seed is not None:
            case = hypothesis_seed(seed)(case)
        print(f"{case.__name__}: {examples} examples", flush=True)
        case()
    print("no reader failure found")


def run_atheris(argv: list[str]) -> None:
    import atheris

    workdir = Path(tempfile.mkdtemp(prefix="chaosmeas-fuzz-"))

    def one_input(data: bytes) -> None:
        suffix = ".wav" if data[:1] == b"W" else ".csv"
        path = workdir / f"case{suffix}"
        path.write_bytes(data[1:])
        check_reader(path)

    atheris.instrument_all()
    atheris.Setup(argv, one_input)
    atheris.Fuzz()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--atheris", action="store_true")
    args, rest = parser.parse_known_args()
    warnings.simplefilter("error", RuntimeWarning)  # sloppy numerics count as findings
    if args.atheris:
        run_atheris([sys.argv[0], *rest])
    else:
        run_hypothesis(args.examples, args.seed)


if __name__ == "__main__":
    main()
