"""The rendered copies of the notebooks (``docs/notebooks/``, written by
``scripts/render_notebooks.py``) are up to date with the notebooks' sources, complete and
self-consistent; and the notebooks import nothing they do not use.

Nothing is executed here: the first line of each rendered file records the SHA-256 of the
notebook's cells, which is recomputed from the stored notebook and compared.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
RENDER = "python scripts/render_notebooks.py"


def _renderer():
    spec = importlib.util.spec_from_file_location("render_notebooks", ROOT / "scripts" /
                                                  "render_notebooks.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


render = _renderer()


def _notebook(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _code(path: Path) -> str:
    return "\n".join(
        "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        for cell in _notebook(path)["cells"]
        if cell["cell_type"] == "code"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_rendered_copy_is_up_to_date(path: Path):
    out = render.rendered_path(path)
    assert out.exists(), f"{out.relative_to(ROOT)} is missing: run {RENDER} {path.stem[:2]}"
    first = out.read_text(encoding="utf-8").splitlines()[0]
    found = render.HEADER.match(first)
    assert found, f"{out.name}: no render header on its first line"
    assert found.group(1) == f"notebooks/{path.name}"
    assert found.group(2) == render.source_hash(_notebook(path)), (
        f"{path.name} changed since {out.name} was rendered: run {RENDER} {path.stem[:2]}"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_rendered_copy_shows_every_cell_and_its_figures(path: Path):
    out = render.rendered_path(path)
    text = out.read_text(encoding="utf-8")
    cells = _notebook(path)["cells"]
    code = [c for c in cells if c["cell_type"] == "code" and "".join(c["source"]).strip()]
    assert text.count("```python\n") == len(code)
    assert "Traceback" not in text and "data:image" not in text
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)|<img [^>]*src=\"([^\"]+)\"", text)
    linked = {a or b for a, b in links}
    files = out.parent / f"{path.stem}_files"
    present = {f"{files.name}/{p.name}" for p in files.glob("*")} if files.exists() else set()
    assert linked <= present, f"{out.name} links to missing files: {sorted(linked - present)}"
    assert present <= linked, f"{files.name} holds files nothing links: {sorted(present - linked)}"


def test_nothing_rendered_without_a_notebook_and_the_index_lists_all():
    folder = render.RENDERED
    stems = {p.stem for p in NOTEBOOKS}
    copies = {p.stem for p in folder.glob("*.md") if p.name != "README.md"}
    assert copies == stems
    assert {p.name.removesuffix("_files") for p in folder.glob("*_files")} <= stems
    index = (folder / "README.md").read_text(encoding="utf-8")
    assert all(f"({stem}.md)" in index for stem in stems)


def test_the_hash_sees_a_changed_cell_and_ignores_outputs():
    notebook = _notebook(NOTEBOOKS[0])
    digest = render.source_hash(notebook)
    code = next(c for c in notebook["cells"] if c["cell_type"] == "code")
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "x"}]
    code["execution_count"] = 3
    assert render.source_hash(notebook) == digest
    code["source"] = "".join(code["source"]) + "\n# edited"
    assert render.source_hash(notebook) != digest


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_imports_only_what_it_uses(path: Path):
    tree = ast.parse(_code(path))
    imported = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                imported[(alias.asname or alias.name).split(".")[0]] = alias.name
        elif isinstance(node, ast.ImportFrom):
            for alias in node.names:
                imported[alias.asname or alias.name] = f"{node.module}.{alias.name}"
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    unused = sorted(full for name, full in imported.items() if name not in used)
    assert not unused, f"{path.name} imports but never uses: {unused}"
