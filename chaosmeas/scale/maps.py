"""Two-parameter maps of a scene on Dask: period and lambda1 over a grid (issue 9).

A map asks, at every point (x_i, y_j) of a grid over two scene parameters (eta x u0 of
model A, D x kappa of model B), what the bifurcation diagrams of figures 8 and 11 of
Popp & Stelter (1990) ask along one line: the period p of the section points (section 4:
p-periodic solutions) and the largest Lyapunov exponent lambda1 (saltation-matrix
Benettin method, :mod:`chaosmeas.sim.lyapunov`), with the verdict periodic /
quasi-periodic / chaotic read off lambda1 and its uncertainty.

Every point runs the protocol of :mod:`chaosmeas.sim.protocols` from the scene's initial
state: ``transient`` forcing periods (forced scenes) or section crossings (autonomous
ones) discarded, then ``section_points`` section points for the period and, from the
state where they end, ``lyapunov_periods`` periods for lambda1 (forcing periods, or
natural periods 2 pi). The transient is shared, so a point costs one transient, not two.

Distribution: the grid (flat index k = j * n_x + i, x fastest) is cut into chunks of
``chunk_size`` points; a chunk is one Dask task that runs the numba engine over its points
and returns plain arrays. The client writes each finished chunk as its own Parquet file
``part-NNNNNN.parquet`` (temporary name, then ``os.replace``: a file that exists is
complete) into the dataset folder ``--out``, beside ``_map.json``, the map's definition.
A rerun with the same definition skips the chunks present, so a killed run loses only the
chunks in flight; a worker that dies mid-chunk has its task rerun by the scheduler, and a
chunk is written under its own name, so no point can appear twice. Pyarrow ignores names
starting with ``_`` or ``.``, so ``pandas.read_parquet(out)`` reads exactly the points.
"""

from __future__ import annotations

import json
import math
import os
import time
import uuid
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from chaosmeas._files import atomic_open, atomic_write
from chaosmeas.errors import ChaosmeasError, InputError, SimulationError
from chaosmeas.scale.progress import progress_bar

if TYPE_CHECKING:  # the command line builds its parser from MapSettings: no numpy there
    import numpy as np

    from chaosmeas.sim.scene import Scene

__all__ = [
    "MOTION_COLOURS",
    "QUANTITIES",
    "GridAxis",
    "MapRun",
    "MapSettings",
    "compute_map",
    "map_chunk",
    "map_figure",
    "map_point",
    "motion_of",
    "parse_axis",
    "read_map",
    "serial_map",
]

QUANTITIES = ("period", "lambda1")
MANIFEST = "_map.json"
FORMAT = "chaosmeas-map/1"
# result columns; a swept parameter may not take one of these names
RESULT_COLUMNS = (
    "point",
    "ix",
    "iy",
    "period",
    "lambda1",
    "lambda1_uncertainty",
    "classification",
    "scene",
    "error",
    "cpu_seconds",
)


@dataclass(frozen=True)
class GridAxis:
    """One axis of the map: ``n`` values from ``start`` to ``stop`` inclusive.

    ``name`` is the parameter as the user wrote it (``eta``: the column name), ``resolved``
    the scene's dotted name (``excitation.eta``).
    """

    name: str
    resolved: str
    start: float
    stop: float
    n: int

    @property
    def values(self) -> np.ndarray:
        import numpy as np

        return np.linspace(self.start, self.stop, self.n)


@dataclass(frozen=True)
class MapSettings:
    """What every point computes (see the module docstring for the protocol).

    ``transient`` counts forcing periods (forced scenes) or section crossings (autonomous
    ones), as ``--transient`` does everywhere; ``lyapunov_periods`` forcing periods or
    natural periods 2 pi. ``period`` is the smallest p <= ``max_period`` found in
    ``section_points`` section points (0: none; after a short transient that means "not
    periodic yet", not chaos). lambda1's uncertainty is twice the standard error of
    ``n_blocks`` block estimates.
    """

    quantities: tuple[str, ...] = QUANTITIES
    transient: float = 500.0
    section_points: int = 64
    max_period: int = 32
    lyapunov_periods: float = 200.0
    n_blocks: int = 10
    chunk_size: int = 32

    def __post_init__(self) -> None:
        unknown = [q for q in self.quantities if q not in QUANTITIES]
        if not self.quantities or unknown:
            raise InputError(
                f"--quantity {','.join(self.quantities)}: choose from {', '.join(QUANTITIES)} "
                "(comma separated)"
            )
        if not (math.isfinite(self.transient) and self.transient >= 0):
            raise InputError(f"--transient must be >= 0 periods, got {self.transient}")
        if self.section_points < 2:
            raise InputError(f"--points must be >= 2 section points, got {self.section_points}")
        if self.max_period < 1:
            raise InputError(f"--max-period must be >= 1, got {self.max_period}")
        if not (math.isfinite(self.lyapunov_periods) and self.lyapunov_periods > 0):
            raise InputError(f"--periods must be > 0, got {self.lyapunov_periods}")
        if self.n_blocks < 2:
            raise InputError(f"--blocks must be >= 2 for an uncertainty, got {self.n_blocks}")
        if self.chunk_size < 1:
            raise InputError(f"--chunk must be >= 1 point, got {self.chunk_size}")


@dataclass(frozen=True)
class MapRun:
    """What :func:`compute_map` did: chunks computed now, found on disk, and timings."""

    path: Path
    n_points: int
    n_chunks: int
    computed: int  # chunks
    skipped: int  # chunks
    points_computed: int
    wall_seconds: float
    cpu_seconds: float  # summed over the points computed now, measured on the workers
    n_errors: int  # points whose simulation refused (a row with its error)


# --------------------------------------------------------------------------------------
# the grid
# --------------------------------------------------------------------------------------
def parse_axis(text: str, scene: Scene) -> GridAxis:
    """``"eta=0.5:3:400"`` -> 400 values of the scene parameter eta from 0.5 to 3."""
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    parts = spec.split(":")
    usage = f"{text!r}: write NAME=START:STOP:N, e.g. eta=0.5:3:400"
    if not sep or not name or len(parts) != 3:
        raise InputError(usage)
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise InputError(usage) from None
    if n < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise InputError(f"{text!r}: need finite START, STOP and N >= 1")
    if name in RESULT_COLUMNS:
        raise InputError(f"{text!r}: {name} is a result column; give the dotted name")
    resolved = scene.resolve(name)
    if resolved.split(".")[0] not in ("friction", "parameters", "excitation", "damping"):
        raise InputError(
            f"{text!r}: {resolved} is not a model parameter; map one of "
            f"{', '.join(n for n in scene.param_names() if not n.startswith('initial.'))}"
        )
    return GridAxis(name=name, resolved=resolved, start=start, stop=stop, n=n)


def _check_axes(scene: Scene, x: GridAxis, y: GridAxis) -> None:
    if x.resolved == y.resolved:
        raise InputError(f"--x and --y both vary {x.resolved}; map two different parameters")
    # validate the corners like a scene file before anything runs: a grid reaching into
    # forbidden values (eta <= 0, u0 < 0) is refused at once, not in the middle of a run
    for xv in (x.start, x.stop):
        for yv in (y.start, y.stop):
            scene.with_overrides({x.resolved: float(xv), y.resolved: float(yv)})


def _chunk_bounds(n_points: int, chunk_size: int, chunk: int) -> tuple[int, int]:
    first = chunk * chunk_size
    return first, min(first + chunk_size, n_points)


def _scene_label(scene: Scene) -> str:
    return Path(scene.source).name if scene.source else f"model {scene.model_name}"


# --------------------------------------------------------------------------------------
# one point, one chunk (what a worker runs)
# --------------------------------------------------------------------------------------
def map_point(scene: Scene, settings: MapSettings) -> dict:
    """Period, lambda1 and its uncertainty, and the verdict of one (overridden) scene.

    A refusal of the simulation (chattering guard, step underflow, a parameter the model
    refuses) becomes ``classification = "error"`` with the message, not an exception: one
    bad point must not lose a chunk.
    """
    from chaosmeas.sim.lyapunov import lyapunov_spectrum
    from chaosmeas.sim.protocols import section_period, with_whole_orbit_blocks

    result = {
        "period": None,
        "lambda1": math.nan,
        "lambda1_uncertainty": math.nan,
        "classification": "",
        "error": None,
    }
    start = time.process_time()
    try:
        model = scene.build_model()
        options = scene.integrator_options()
        wants_period = "period" in settings.quantities
        run = section_period(
            model, scene.y0, settings.transient, settings.section_points if wants_period else 0,
            max_period=settings.max_period, section=scene.section, options=options,
        )  # fmt: skip
        if wants_period:
            result["period"] = int(run.period or 0)
        t, y = run.final_t, run.final_y
        if "lambda1" in settings.quantities:
            spectrum = lyapunov_spectrum(
                model, y, periods=settings.lyapunov_periods, transient_periods=0.0, t0=t,
                options=options, n_blocks=settings.n_blocks,
            )  # fmt: skip
            # a periodic orbit's blocks are whole orbits, as in chaosmeas lyapunov
            spectrum = with_whole_orbit_blocks(spectrum, model, run.period)
            result["lambda1"] = spectrum.lambda1
            result["lambda1_uncertainty"] = spectrum.uncertainty
            result["classification"] = spectrum.classification
        else:
            # without lambda1 only the period speaks; no period is not evidence of chaos
            result["classification"] = "periodic" if result["period"] else "unresolved"
    except ChaosmeasError as exc:
        result.update(classification="error", error=f"{type(exc).__name__}: {exc}")
    result["cpu_seconds"] = time.process_time() - start
    return result


def map_chunk(scene: Scene, x: GridAxis, y: GridAxis, settings: MapSettings, chunk: int) -> dict:
    """Columns (numpy arrays and lists) of the points of chunk number ``chunk``."""
    import numpy as np

    n_points = x.n * y.n
    first, last = _chunk_bounds(n_points, settings.chunk_size, chunk)
    points = np.arange(first, last, dtype=np.int64)
    iy, ix = np.divmod(points, x.n)
    xs, ys = x.values[ix], y.values[iy]
    rows = [
        map_point(scene.with_overrides({x.resolved: float(a), y.resolved: float(b)}), settings)
        for a, b in zip(xs, ys)
    ]
    return _columns(points, ix, iy, x, y, xs, ys, rows, _scene_label(scene))


def _columns(points, ix, iy, x, y, xs, ys, rows, label) -> dict:
    import numpy as np

    return {
        "point": points,
        "ix": ix.astype(np.int32),
        "iy": iy.astype(np.int32),
        x.name: np.asarray(xs, dtype=np.float64),
        y.name: np.asarray(ys, dtype=np.float64),
        "period": [r["period"] for r in rows],
        "lambda1": np.array([r["lambda1"] for r in rows], dtype=np.float64),
        "lambda1_uncertainty": np.array([r["lambda1_uncertainty"] for r in rows]),
        "classification": [r["classification"] for r in rows],
        "scene": [label] * len(rows),
        "error": [r["error"] for r in rows],
        "cpu_seconds": np.array([r["cpu_seconds"] for r in rows], dtype=np.float64),
    }


def serial_map(scene: Scene, x: GridAxis, y: GridAxis, settings: MapSettings):
    """The same map computed point by point in this process, without Dask (a reference
    for tests and the benchmark's one-core cost). Returns a DataFrame like :func:`read_map`.
    """
    import numpy as np

    _check_axes(scene, x, y)
    rows, ixs, iys = [], [], []
    for j, b in enumerate(y.values):
        for i, a in enumerate(x.values):
            overridden = scene.with_overrides({x.resolved: float(a), y.resolved: float(b)})
            rows.append(map_point(overridden, settings))
            ixs.append(i)
            iys.append(j)
    ix, iy = np.array(ixs), np.array(iys)
    points = iy * x.n + ix
    columns = _columns(points, ix, iy, x, y, x.values[ix], y.values[iy], rows, _scene_label(scene))
    return _dataframe(_table(columns))


# --------------------------------------------------------------------------------------
# the dataset on disk
# --------------------------------------------------------------------------------------
def _table(columns: dict):
    import pyarrow as pa

    data = dict(columns)
    data["period"] = pa.array(data["period"], type=pa.int64())  # None: not computed
    data["error"] = pa.array(data["error"], type=pa.string())
    return pa.table(data)


def _dataframe(table):
    return table.to_pandas().sort_values("point", kind="stable").reset_index(drop=True)


def _manifest(scene: Scene, x: GridAxis, y: GridAxis, settings: MapSettings) -> dict:
    # the scene's validated tables, not its file name: the same file edited is another map
    return json.loads(
        json.dumps(
            {
                "format": FORMAT,
                "scene": _scene_label(scene),
                "model": scene.model_name,
                "scene_tables": scene.raw,
                "x": asdict(x),
                "y": asdict(y),
                "settings": asdict(settings),
            },
            default=str,
        )
    )


def _prepare_dataset(out: Path, manifest: dict) -> None:
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file; a map is a folder of Parquet parts")
    found = out / MANIFEST
    if out.is_dir() and not found.exists() and any(out.iterdir()):
        raise InputError(f"--out {out} is a non-empty folder that holds no map; choose another")
    if found.exists():
        try:
            previous = json.loads(found.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise InputError(f"--out {out}: {MANIFEST} is unreadable; delete the folder") from None
        if previous != manifest:
            differing = sorted(k for k in manifest if previous.get(k) != manifest[k])
            raise InputError(
                f"--out {out} holds a different map (differs in: {', '.join(differing)}); "
                "rerun with the same scene, axes and settings to resume, or choose another --out"
            )
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create --out {out}: {exc.strerror or exc}") from None
    text = json.dumps(manifest, indent=2)
    atomic_write(found, text + "\n", what="--out")


def _part_name(chunk: int) -> str:
    return f"part-{chunk:06d}.parquet"


def _present_chunks(out: Path, n_points: int, chunk_size: int, n_chunks: int) -> set[int]:
    """Chunks whose part file exists with the right number of rows (others are redone)."""
    import pyarrow.parquet as pq

    present = set()
    for chunk in range(n_chunks):
        path = out / _part_name(chunk)
        if not path.exists():
            continue
        first, last = _chunk_bounds(n_points, chunk_size, chunk)
        try:
            if pq.ParquetFile(path).metadata.num_rows == last - first:
                present.add(chunk)
        except Exception:  # any unreadable part is simply recomputed
            pass
    return present


def _write_part(out: Path, chunk: int, columns: dict) -> None:
    import pyarrow.parquet as pq

    table = _table(columns)
    with atomic_open(out / _part_name(chunk), "wb", what="--out") as stream:
        pq.write_table(table, stream)


def read_map(path: str | os.PathLike):
    """The map dataset ``path`` as a DataFrame, one row per point, sorted by point."""
    import pyarrow.dataset as ds

    path = Path(path)
    if not (path / MANIFEST).exists():
        raise InputError(f"{path} is not a chaosmeas map (no {MANIFEST}); give the --out folder")
    return _dataframe(ds.dataset(path, format="parquet").to_table())


def read_manifest(path: str | os.PathLike) -> dict:
    """The definition (scene, axes, settings) a map folder was computed with."""
    return json.loads((Path(path) / MANIFEST).read_text(encoding="utf-8"))


# --------------------------------------------------------------------------------------
# the distributed run
# --------------------------------------------------------------------------------------
def compute_map(
    scene: Scene,
    x: GridAxis,
    y: GridAxis,
    settings: MapSettings,
    out: str | os.PathLike,
    client,
    *,
    progress: bool = True,
    on_chunk: Callable[[int, int], None] | None = None,
) -> MapRun:
    """Compute the map on the Dask ``client``, writing ``out`` chunk by chunk; resumable.

    Chunks already in ``out`` (same definition) are skipped. ``on_chunk(chunk, n_written)``
    is called after each part file is in place. A chunk whose task fails (a bug, a worker
    killed more often than Dask retries) is not written; the others are, and a
    SimulationError then says how many are missing: rerunning computes only those.
    """
    import numpy as np
    from distributed import as_completed

    _check_axes(scene, x, y)
    out = Path(out)
    n_points = x.n * y.n
    n_chunks = math.ceil(n_points / settings.chunk_size)
    _prepare_dataset(out, _manifest(scene, x, y, settings))
    present = _present_chunks(out, n_points, settings.chunk_size, n_chunks)
    todo = [c for c in range(n_chunks) if c not in present]
    start = time.perf_counter()
    token = uuid.uuid4().hex[:8]
    futures = {
        client.submit(map_chunk, scene, x, y, settings, c, key=f"map-chunk-{token}-{c}"): c
        for c in todo
    }
    bar = progress_bar(len(futures), "map", "chunk", enabled=progress)
    failed: list[tuple[int, BaseException]] = []
    cpu, n_errors, written, n_new = 0.0, 0, 0, 0
    for future in as_completed(futures):
        chunk = futures[future]
        bar.update(1)
        try:
            columns = future.result()
        except Exception as exc:  # reported below, the other chunks go on
            failed.append((chunk, exc))
            continue
        finally:
            future.release()
        _write_part(out, chunk, columns)
        written += 1
        n_new += len(columns["point"])
        cpu += float(np.sum(columns["cpu_seconds"]))
        n_errors += sum(c == "error" for c in columns["classification"])
        if on_chunk is not None:
            on_chunk(chunk, written)
    bar.close()
    if failed:
        chunk, exc = failed[0]
        raise SimulationError(
            f"{len(failed)} of {len(todo)} chunks failed (chunk {chunk}: "
            f"{type(exc).__name__}: {exc}); {written} were written to {out}: rerun the same "
            "command to compute only the missing ones"
        )
    return MapRun(
        path=out,
        n_points=n_points,
        n_chunks=n_chunks,
        computed=written,
        skipped=len(present),
        points_computed=n_new,
        wall_seconds=time.perf_counter() - start,
        cpu_seconds=cpu,
        n_errors=n_errors,
    )


# --------------------------------------------------------------------------------------
# the figure
# --------------------------------------------------------------------------------------
MOTION_COLOURS = {
    "chaotic": "black",
    "quasi-periodic": "#e7298a",
    "no period found": "0.82",
    "error": "white",
}
"""Colours of the cells that are not p-periodic in :func:`map_figure`."""

# one qualitative colour per period, none of them black, grey, white or the torus pink
_PERIOD_COLOURS = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#bcbd22", "#17becf",
    "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#dbdb8d", "#9edae5",
)  # fmt: skip


def motion_of(period, classification: str) -> str:
    """What a map cell shows: "p = k" when the section repeats with period k, else the
    verdict of lambda1 ("chaotic", "quasi-periodic"), "no period found" (lambda1 < 0 but
    no period <= max_period yet, or lambda1 not computed) or "error"."""
    if classification == "error":
        return "error"
    if period is not None and period == period and int(period) > 0:
        return f"p = {int(period)}"
    if classification in ("chaotic", "quasi-periodic"):
        return classification
    return "no period found"


def map_figure(table, x_name: str, y_name: str, *, title: str | None = None):
    """The motion and lambda1 over the grid, one panel each (those present in ``table``).

    The motion panel has a discrete colour per period found (labelled "p = k" in the
    legend), black for chaos (lambda1 above its uncertainty), pink for quasi-periodic
    motion (lambda1 zero within it), light grey where no period was found and lambda1 says
    neither (:func:`motion_of`). The lambda1 panel is diverging around 0 with each side
    scaled to its own extreme, so a weakly chaotic cell is as red as the most chaotic one
    is, not washed out by a strongly attracting one.
    """
    import numpy as np
    from matplotlib import colors
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from chaosmeas.sim.plots import parameter_label

    nx, ny = int(table["ix"].max()) + 1, int(table["iy"].max()) + 1
    xs = np.sort(table[x_name].unique())
    ys = np.sort(table[y_name].unique())
    extent = (*_extent(xs), *_extent(ys))
    panels = []
    if table["period"].notna().any() or (table["classification"] != "").any():
        panels.append("motion")
    lam = table["lambda1"].to_numpy(dtype=float, na_value=np.nan)
    if np.isfinite(lam).any():
        panels.append("lambda1")
    fig = Figure(figsize=(5.6 * max(1, len(panels)), 4.4), layout="constrained")
    axes = fig.subplots(1, max(1, len(panels)), squeeze=False)[0]
    ix, iy = table["ix"].to_numpy(), table["iy"].to_numpy()
    for ax, quantity in zip(axes, panels):
        if quantity == "motion":
            motions = [
                motion_of(p, c)
                for p, c in zip(table["period"].tolist(), table["classification"].tolist())
            ]
            periods = sorted({int(m[4:]) for m in motions if m.startswith("p = ")})
            labels = [f"p = {p}" for p in periods] + [
                m for m in MOTION_COLOURS if m in set(motions)
            ]
            palette = [_PERIOD_COLOURS[i % len(_PERIOD_COLOURS)] for i in range(len(periods))]
            palette += [MOTION_COLOURS[m] for m in labels[len(periods) :]]
            code = {label: i for i, label in enumerate(labels)}
            grid = np.full((ny, nx), np.nan)
            grid[iy, ix] = [code[m] for m in motions]
            cmap = colors.ListedColormap(palette or ["0.82"], name="motion")
            norm = colors.BoundaryNorm(np.arange(-0.5, len(palette) + 0.5), cmap.N)
            ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, norm=norm,
                      extent=extent, interpolation="nearest")  # fmt: skip
            handles = [
                Patch(facecolor=c, edgecolor="0.3", linewidth=0.5, label=label)
                for label, c in zip(labels, palette)
            ]
            ax.legend(handles=handles, title="motion", loc="upper left",
                      bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)  # fmt: skip
            ax.set_title("period on the section, else verdict of $\\lambda_1$")
        else:
            grid = np.full((ny, nx), np.nan)
            grid[iy, ix] = lam
            finite = grid[np.isfinite(grid)]
            low = min(float(np.min(finite)), -1e-12)
            high = max(float(np.max(finite)), 1e-12)
            grid = np.where(np.isneginf(grid), low, grid)
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="RdBu_r",
                              norm=colors.TwoSlopeNorm(0.0, low, high), extent=extent,
                              interpolation="nearest")  # fmt: skip
            bar = fig.colorbar(image, ax=ax, label=r"$\lambda_1$ (per unit of model time)")
            bar.set_ticks([low, low / 2, 0.0, high / 2, high])
            bar.ax.axhline(0.0, color="k", lw=0.8)
            ax.set_title("largest Lyapunov exponent (red: > 0)")
        ax.set_xlabel(parameter_label(x_name))
        ax.set_ylabel(parameter_label(y_name))
    if title:
        fig.suptitle(title)
    return fig


def _extent(values: np.ndarray) -> tuple[float, float]:
    if values.size == 1:
        return float(values[0]) - 0.5, float(values[0]) + 0.5
    step = (values[-1] - values[0]) / (values.size - 1)
    return float(values[0] - step / 2), float(values[-1] + step / 2)
