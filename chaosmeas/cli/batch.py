"""``chaosmeas analyse-batch``: analyse a whole measurement campaign on Dask.

    chaosmeas analyse-batch PATHS... [--scheduler local|ADDRESS] [--out results.parquet]
                            [--reports DIR] [--preset fast|default|accurate] [--max-dim M]
                            [--column NAME|all] [--rate HZ] [--despike]

A thin shell over :mod:`chaosmeas.scale.batch`: one row per file with the JSON contract of
``analyse-file`` flattened; a file that fails is a row with its error, never an aborted
batch; ``--column all`` gives one row per signal of each file. PATHS may be files or
folders (folders contribute their recordings: text, WAV, FLAC/OGG, TDMS, UFF, MAT, HDF5,
compressed text).
Exit code 0 when the table was written, even if some files failed (their rows say why).
"""

from __future__ import annotations

from pathlib import Path

from chaosmeas.errors import InputError

_SUFFIXES = (
    ".csv", ".txt", ".dat", ".tsv", ".wav", ".flac", ".ogg", ".tdms", ".uff", ".unv",
    ".mat", ".h5", ".hdf5", ".gz", ".bz2", ".xz", ".zip",
)  # fmt: skip


def register(subparsers) -> None:
    from chaosmeas.presets import PRESET_NAMES

    cmd = subparsers.add_parser(
        "analyse-batch",
        help="analyse many recordings on Dask: one Parquet row per file",
        description="Run analyse-file over many recordings on a Dask cluster; one row per "
        "file (verdict, D2 and its uncertainty, delay, ...); failing files get a row with "
        "their error.",
    )
    cmd.add_argument("paths", nargs="+", metavar="PATHS", help="files, or folders of files")
    cmd.add_argument(
        "--scheduler",
        help="Dask scheduler address (tcp://host:8786); default or 'local': a local cluster",
    )
    cmd.add_argument("--workers", type=int, help="workers of the local cluster (default: cores)")
    cmd.add_argument("--out", default="results.parquet", help="Parquet table (results.parquet)")
    cmd.add_argument("--reports", metavar="DIR", help="also write one report folder per file")
    cmd.add_argument("--preset", choices=PRESET_NAMES, help="accuracy/time preset (analyse-file)")
    cmd.add_argument("--max-dim", type=int, default=10, help="largest m (default 10)")
    cmd.add_argument(
        "--column",
        help="signal in every file: NAME or INDEX, or 'all' for one row per signal",
    )
    cmd.add_argument("--rate", type=float, help="sampling rate in Hz for files without one")
    cmd.add_argument(
        "--despike",
        action="store_true",
        help="replace isolated spikes and dropouts by linear interpolation",
    )
    cmd.add_argument("--seed", type=int, default=0, help="seed of the surrogates (default 0)")
    cmd.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmd.set_defaults(func=run_batch)


def expand_paths(items: list[str]) -> list[str]:
    """Files as given; a folder contributes its recordings (sorted), not recursing."""
    paths: list[str] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.suffix.lower() in _SUFFIXES)
            if not found:
                raise InputError(f"folder {item} holds no {', '.join(_SUFFIXES)} files")
            paths.extend(str(p) for p in found)
        else:
            # a missing file is not a reason to abort the others: its row will say so
            paths.append(str(path))
    return paths


def run_batch(args) -> int:
    from chaosmeas.scale import dask_client, require_dask
    from chaosmeas.scale.batch import BatchSettings, analyse_batch

    require_dask("chaosmeas analyse-batch")
    settings = BatchSettings(
        preset=args.preset,
        max_dim=args.max_dim,
        column=args.column,
        rate=args.rate,
        despike=args.despike,
        seed=args.seed,
    )
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    paths = expand_paths(args.paths)
    with dask_client(args.scheduler, n_workers=args.workers) as client:
        table = analyse_batch(
            paths, client, settings, out=args.out, reports=args.reports,
            progress=not args.no_progress,
        )  # fmt: skip
    failed = table["error"].notna()
    verdicts = table.loc[~failed, "verdict"].value_counts()
    found = ", ".join(f"{verdicts[k]} {k}" for k in sorted(verdicts.index)) or "none"
    print(
        f"Analysed {len(paths)} files ({len(table)} rows): {found}; {int(failed.sum())} failed "
        f"(their rows carry the error). Table written to {args.out}."
    )
    for _, row in table[failed].head(10).iterrows():
        print(f"  {row['path']}: {row['error_type']}: {row['error']}")
    return 0
