"""``chaosmeas synth``: write the labelled synthetic data set (issue 4).

A thin shell over :func:`chaosmeas.datasets.synth.build_set`: series files and ``manifest.csv``.
"""

from __future__ import annotations

import argparse
import sys


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "synth",
        help="write the labelled synthetic data set (regular / chaotic / noise)",
        description="Simulate models A and B, the beam C and plate D surrogates measured "
        "like an interferometer, chaotic reference systems and noise controls, and write "
        "them with a manifest of labels and their evidence.",
    )
    parser.add_argument("--out", default="data_synthetic", help="folder (default data_synthetic)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the whole set (default 0)")
    parser.add_argument(
        "--size",
        choices=("small", "full"),
        default="small",
        help="small: 5000 samples per file (the committed set); full: 20000",
    )
    parser.add_argument(
        "--only", nargs="+", metavar="GENERATOR", help="write only these generators' files"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from chaosmeas.datasets.synth import build_set, generators

    if args.only:
        unknown = sorted(set(args.only) - set(generators()))
        if unknown:
            from chaosmeas.errors import InputError

            raise InputError(
                f"unknown generator(s) {', '.join(unknown)}; choose from {', '.join(generators())}"
            )

    def progress(name: str) -> None:
        if not args.quiet:
            print(f"writing {name}", file=sys.stderr, flush=True)

    rows = build_set(
        args.out,
        seed=args.seed,
        size=args.size,
        only=tuple(args.only) if args.only else None,
        progress=progress,
    )
    counts: dict[str, int] = {}
    for row in rows:
        counts[row.label] = counts.get(row.label, 0) + 1
    summary = ", ".join(f"{counts[k]} {k}" for k in sorted(counts))
    print(f"wrote {len(rows)} files and manifest.csv to {args.out} ({summary})")
    return 0
