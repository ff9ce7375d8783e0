"""``chaosmeas map``: period and lambda1 over a grid of two scene parameters, on Dask.

    chaosmeas map SCENE --x eta=0.5:3:400 --y u0=0:1:200 [--quantity period,lambda1]
                        [--scheduler local|ADDRESS] [--out map.parquet] [--plot map.png]
                        [--transient P] [--points K] [--periods P] [--chunk N] [--set ...]

A thin shell over :mod:`chaosmeas.scale.maps`. ``--out`` is a Parquet dataset folder
written chunk by chunk; rerunning the same command resumes it (chunks present are
skipped). Without ``--scheduler`` a local cluster (one single-threaded worker process per
core) is started and closed by the command.
"""

from __future__ import annotations

from pathlib import Path

from chaosmeas.cli.simulate import TRANSIENT_HELP
from chaosmeas.errors import InputError
from chaosmeas.scale.maps import MapSettings


def register(subparsers) -> None:
    cmd = subparsers.add_parser(
        "map",
        help="period and lambda1 over a two-parameter grid, on Dask (resumable Parquet)",
        description="Two-parameter map of a scene: at every grid point the period of the "
        "section points and lambda1 (saltation-matrix Benettin method), computed in chunks "
        "on a Dask cluster and written chunk by chunk to a Parquet dataset.",
    )
    defaults = MapSettings()
    cmd.add_argument("scene", help="scene TOML file or bundled scene name (e.g. model_a)")
    cmd.add_argument("--x", required=True, metavar="NAME=A:B:N", help="first axis: eta=0.5:3:400")
    cmd.add_argument("--y", required=True, metavar="NAME=A:B:N", help="second axis: u0=0:1:200")
    cmd.add_argument(
        "--quantity",
        default="period,lambda1",
        help="what to compute at each point: period, lambda1 or both (default both)",
    )
    cmd.add_argument(
        "--scheduler",
        help="Dask scheduler address (tcp://host:8786); default or 'local': a local cluster",
    )
    cmd.add_argument("--workers", type=int, help="workers of the local cluster (default: cores)")
    cmd.add_argument(
        "--out", default="map.parquet", help="Parquet dataset folder (default map.parquet)"
    )
    cmd.add_argument("--plot", help="write the map as PNG (period and lambda1 panels)")
    cmd.add_argument(
        "--transient",
        type=float,
        default=defaults.transient,
        metavar="P",
        help=f"discard first at every point: {TRANSIENT_HELP} (default "
        f"{defaults.transient:g}; slow orbits of model A need thousands)",
    )
    cmd.add_argument(
        "--points",
        type=int,
        default=defaults.section_points,
        help=f"section points for the period (default {defaults.section_points})",
    )
    cmd.add_argument(
        "--max-period",
        type=int,
        default=defaults.max_period,
        help=f"largest period looked for (default {defaults.max_period})",
    )
    cmd.add_argument(
        "--periods",
        type=float,
        default=defaults.lyapunov_periods,
        help="periods over which lambda1 is measured after the section points: forcing "
        "periods, or natural periods 2 pi of an autonomous scene (default "
        f"{defaults.lyapunov_periods:g})",
    )
    cmd.add_argument(
        "--blocks", type=int, default=defaults.n_blocks, help="blocks for lambda1's uncertainty"
    )
    cmd.add_argument(
        "--chunk",
        type=int,
        default=defaults.chunk_size,
        help=f"grid points per Dask task and per part file (default {defaults.chunk_size})",
    )
    cmd.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a scene value for the whole map (repeatable)",
    )
    cmd.add_argument("--no-progress", action="store_true", help="no progress bar")
    cmd.set_defaults(func=run_map)


def run_map(args) -> int:
    from chaosmeas.scale import dask_client, require_dask
    from chaosmeas.scale.maps import compute_map, map_figure, parse_axis, read_map
    from chaosmeas.sim.scene import load_scene, parse_assignment

    require_dask("chaosmeas map")
    scene = load_scene(args.scene)
    if args.set:
        scene = scene.with_overrides(dict(parse_assignment(item) for item in args.set))
    x, y = parse_axis(args.x, scene), parse_axis(args.y, scene)
    settings = MapSettings(
        quantities=tuple(q.strip() for q in args.quantity.split(",") if q.strip()),
        transient=args.transient,
        section_points=args.points,
        max_period=args.max_period,
        lyapunov_periods=args.periods,
        n_blocks=args.blocks,
        chunk_size=args.chunk,
    )
    if args.plot and Path(args.plot).suffix.lower() != ".png":
        raise InputError(f"--plot {args.plot}: give a .png file name")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    with dask_client(args.scheduler, n_workers=args.workers) as client:
        run = compute_map(scene, x, y, settings, args.out, client, progress=not args.no_progress)
    table = read_map(args.out)
    counts = table["classification"].value_counts()
    found = ", ".join(f"{counts[k]} {k}" for k in sorted(counts.index))
    per_point = run.cpu_seconds / max(1, run.points_computed)
    print(
        f"Map of {x.resolved} ({x.n} values) x {y.resolved} ({y.n} values) of model "
        f"{scene.model_name}: {run.n_points} points in {run.n_chunks} chunks, {run.computed} "
        f"computed now, {run.skipped} found in {args.out}. Verdicts: {found}. "
        + (
            f"{run.wall_seconds:.1f} s wall, {per_point:.3g} CPU-s per point on the workers."
            if run.computed
            else "Nothing left to compute."
        )
    )
    if args.plot:
        figure = map_figure(table, x.name, y.name, title=scene.title or f"model {scene.model_name}")
        from chaosmeas.io.write import save_figure

        save_figure(figure, args.plot)
        print(f"Plot written to {args.plot}.")
    return 0
