"""Render the notebooks of ``notebooks/`` into ``docs/notebooks/`` for readers who browse them.

The notebooks are stored without outputs (readable diffs); a reader on a forge or in an
editor then sees no figure. This script executes each notebook in a fresh kernel (in the
notebooks folder, importing this checkout's chaosmeas) and writes a Markdown copy with its
outputs: ``docs/notebooks/<name>.md``, the figures as PNG files beside it in
``docs/notebooks/<name>_files/``, and an index ``docs/notebooks/README.md``. Markdown with
PNG files renders on GitHub and GitLab, in editors and offline.

The first line of each rendered file records the SHA-256 of the notebook's cells (type and
source, :func:`source_hash`); ``tests/test_notebooks_rendered.py`` compares it with the
notebook, without executing anything, and fails when a notebook changed since it was
rendered. Regenerate with one command from the repository root::

    python scripts/render_notebooks.py            # all notebooks (a few minutes)
    python scripts/render_notebooks.py 04         # only those whose name contains "04"

Needs nbclient, nbformat and ipykernel (the ``test`` or ``notebooks`` extra).
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
RENDERED = ROOT / "docs" / "notebooks"
CELL_TIMEOUT = 900  # seconds; the first run also compiles the numba kernels
HEADER = re.compile(r"^<!-- rendered from (\S+) by scripts/render_notebooks.py; "
                    r"source sha256 ([0-9a-f]{64}) -->$")  # fmt: skip
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_DATA_IMG = re.compile(r'src="data:image/png;base64,([^"]+)"')
_STYLE = re.compile(r"<style>.*?</style>", re.S)


def source_hash(notebook) -> str:
    """SHA-256 of the notebook's cells: their types and sources, nothing else (outputs,
    execution counts and metadata do not change what a reader is shown to run). A source
    stored as a list of lines (the .ipynb JSON) hashes as the joined string (nbformat)."""
    cells = [[cell["cell_type"], _text(cell["source"])] for cell in notebook["cells"]]
    text = json.dumps(cells, ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def header(path: Path, digest: str) -> str:
    """The first line of a rendered file (what :data:`HEADER` parses)."""
    return (
        f"<!-- rendered from {path.relative_to(ROOT).as_posix()} by "
        f"scripts/render_notebooks.py; source sha256 {digest} -->"
    )


def rendered_path(notebook_path: Path) -> Path:
    return RENDERED / f"{notebook_path.stem}.md"


def execute(path: Path):
    """Run every cell in a fresh kernel in ``notebooks/``; the executed notebook."""
    import nbclient
    import nbclient.exceptions
    import nbformat

    notebook = nbformat.read(path, as_version=4)
    # the kernel imports this checkout's chaosmeas, whatever is installed
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
    )
    os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    client = nbclient.NotebookClient(
        notebook,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    try:
        client.execute()
    except nbclient.exceptions.CellExecutionError as error:
        raise SystemExit(f"{path.name} failed, nothing rendered for it:\n{error}") from None
    return notebook


def _fence(text: str, language: str = "") -> str:
    ticks = "```"
    while ticks in text:
        ticks += "`"
    return f"{ticks}{language}\n{text.rstrip()}\n{ticks}"


def _text(value) -> str:
    return value if isinstance(value, str) else "".join(value)


def to_markdown(notebook, path: Path, files: Path) -> str:
    """The executed notebook as Markdown; images are written into ``files``."""
    digest = source_hash(notebook)
    parts = [header(path, digest)]
    count = 0

    def image(png: bytes, cell: int) -> str:
        nonlocal count
        count += 1
        name = f"cell{cell:02d}_{count:02d}.png"
        files.mkdir(parents=True, exist_ok=True)
        (files / name).write_bytes(png)
        return f"{files.name}/{name}"

    for index, cell in enumerate(notebook.cells):
        source = _text(cell.source)
        if cell.cell_type == "markdown":
            parts.append(source.strip())
            continue
        if cell.cell_type != "code" or not source.strip():
            continue
        parts.append(_fence(source, "python"))
        for output in cell.get("outputs", []):
            kind = output.get("output_type")
            if kind == "stream":
                parts.append(_fence(_ANSI.sub("", _text(output["text"]))))
            elif kind == "error":
                trace = _ANSI.sub("", "\n".join(output.get("traceback", [])))
                parts.append(_fence(trace or f"{output['ename']}: {output['evalue']}"))
            elif kind in ("display_data", "execute_result"):
                data = output.get("data", {})
                if "image/png" in data:
                    link = image(base64.b64decode(_text(data["image/png"])), index)
                    parts.append(f"![output of cell {index}]({link})")
                elif "text/html" in data:
                    # forges do not show data: URIs nor <style>: images become files
                    page = _STYLE.sub("", _text(data["text/html"]))
                    page = _DATA_IMG.sub(
                        lambda m, cell=index: f'src="{image(base64.b64decode(m.group(1)), cell)}"',
                        page,
                    )
                    parts.append(page.strip())
                elif "text/plain" in data:
                    parts.append(_fence(_text(data["text/plain"])))
    return "\n\n".join(parts) + "\n"


def render(path: Path) -> Path:
    """Execute ``path`` and write its rendered copy; the copy's path."""
    out = rendered_path(path)
    files = RENDERED / f"{path.stem}_files"
    staging = RENDERED / f".{path.stem}_files.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    notebook = execute(path)
    text = to_markdown(notebook, path, staging)
    shutil.rmtree(files, ignore_errors=True)
    if staging.exists():
        staging.rename(files)
    out.write_text(text.replace(f"{staging.name}/", f"{files.name}/"), encoding="utf-8")
    return out


def write_index(paths: list[Path]) -> Path:
    """``docs/notebooks/README.md``: one line per notebook, its title and both files."""
    import nbformat

    lines = [
        "# The notebooks, rendered",
        "",
        "Executed copies of `notebooks/*.ipynb` with their outputs, written by",
        "`python scripts/render_notebooks.py` (the notebooks themselves are stored without",
        "outputs). `tests/test_notebooks_rendered.py` fails when a notebook changed since its",
        "copy was rendered.",
        "",
    ]
    for path in paths:
        notebook = nbformat.read(path, as_version=4)
        title = next(
            (
                line.lstrip("# ").strip()
                for cell in notebook.cells
                if cell.cell_type == "markdown"
                for line in _text(cell.source).splitlines()
                if line.startswith("# ")
            ),
            path.stem,
        )
        lines.append(
            f"* [{title}]({path.stem}.md) (source: [{path.name}](../../notebooks/{path.name}))"
        )
    index = RENDERED / "README.md"
    index.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return index


def main(argv: list[str]) -> int:
    paths = sorted(NOTEBOOKS.glob("*.ipynb"))
    chosen = [p for p in paths if not argv or any(a in p.name for a in argv)]
    if not chosen:
        print(f"no notebook in {NOTEBOOKS} matches {argv}", file=sys.stderr)
        return 2
    RENDERED.mkdir(parents=True, exist_ok=True)
    for path in chosen:
        start = time.perf_counter()
        out = render(path)
        print(f"{out.relative_to(ROOT)}: {time.perf_counter() - start:.1f} s")
    print(write_index(paths).relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
