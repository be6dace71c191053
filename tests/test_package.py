"""The public API, the console script and its error handling."""

import subprocess
import sys

import numpy as np
import pytest

import doffsim
from doffsim.cli import main


def test_every_name_in_all_imports():
    assert len(doffsim.__all__) == len(set(doffsim.__all__))
    for name in doffsim.__all__:
        assert getattr(doffsim, name) is not None, name
    assert doffsim.__version__


def test_all_lists_the_core_api():
    for name in ("build_scene", "Anthropometry", "DoffsimError", "reba", "rula", "Stance",
                 "generate_demonstration", "plan_demonstration", "execute_plan", "Plan",
                 "run_study"):
        assert name in doffsim.__all__


def test_error_root():
    for name in ("InvalidValueError", "UnknownNameError", "ModelError"):
        assert issubclass(getattr(doffsim, name), doffsim.DoffsimError)


def test_scene_command_renders_a_png(tmp_path, capsys):
    out = tmp_path / "scene.png"
    code = main(
        [
            "scene",
            "--subject",
            "p5-female",
            "--stance",
            "0.8,0,3.14",
            "--seconds",
            "0.2",
            "--render",
            str(out),
            "--width",
            "320",
            "--height",
            "240",
        ]
    )
    assert code == 0
    assert "stature 1.52" in capsys.readouterr().out
    from PIL import Image

    image = np.asarray(Image.open(out))
    assert image.shape == (240, 320, 3)
    assert image.std() > 10  # not a blank frame


@pytest.mark.parametrize(
    "argv",
    [
        ["scene", "--subject", "p50-dragon"],
        ["scene", "--stance", "0.1,0,0"],
        ["scene", "--stance", "a,b,c"],
        ["scene", "--tools", "left=hammer"],
        ["scene", "--view", "upside-down", "--render", "/tmp/x.png"],
        ["scene", "--seconds", "abc"],
        ["no-such-command"],
    ],
)
def test_bad_cli_input_is_one_line_with_exit_2(argv):
    result = subprocess.run(
        [sys.executable, "-m", "doffsim.cli", *argv], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_unwritable_render_path(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert (
        main(
            ["scene", "--render", str(blocker / "sub" / "a.png"), "--width", "64", "--height", "48"]
        )
        == 2
    )


def test_pyproject_lists_every_package():
    """A non-editable install ships only the packages pyproject lists."""
    from pathlib import Path

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    root = Path(__file__).resolve().parent.parent
    listed = set(
        tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(p.parent.relative_to(root).parts) for p in (root / "doffsim").rglob("__init__.py")
    }
    found |= {"doffsim_models"} | {
        f"doffsim_models.{d.name}"
        for d in (root / "models").iterdir()
        if d.is_dir() and d.name != "__pycache__"
    }
    assert found == listed


def _readme_layout() -> list[str]:
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    block = text.split("<!-- layout -->", 1)[1].split("```", 2)[1]
    return [line.split()[0] for line in block.splitlines() if line.strip()]


def test_readme_layout_is_the_tree():
    """The README's layout lists every top-level module and package of doffsim, and only those."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    listed = _readme_layout()
    assert len(listed) == len(set(listed))
    tree = {f"doffsim/{p.name}" for p in (root / "doffsim").glob("*.py") if p.name != "__init__.py"}
    tree |= {f"doffsim/{p.parent.name}/" for p in (root / "doffsim").glob("*/__init__.py")}
    assert {p for p in listed if p.startswith("doffsim/")} == tree
    for path in listed:
        assert (root / path).exists(), path


def test_the_top_level_is_the_data_flow_and_a_few_foundations():
    # The stages of the data flow, each a module or package at the top.
    stages = ("demo/", "segment.py", "process/", "stance.py", "ik/", "pipelines/", "execute/",
              "evaluate.py", "planner.py", "study/")
    listed = _readme_layout()
    positions = [listed.index(f"doffsim/{s}") for s in stages]
    assert positions == sorted(positions) == list(range(len(stages)))  # first, in flow order


def _runtime_imports(path) -> set[str]:
    """The doffsim modules a file imports when it runs (not those under TYPE_CHECKING)."""
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
               and getattr(node.test, "id", "") == "TYPE_CHECKING" for n in ast.walk(node)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("doffsim")}


def test_the_pipelines_take_the_processed_segment_and_nothing_older():
    """No pipeline module reads the raw demonstration or the human model; siblings apart."""
    from pathlib import Path

    folder = Path(__file__).resolve().parent.parent / "doffsim" / "pipelines"
    for path in folder.glob("*.py"):
        imports = _runtime_imports(path)
        raw = {m for m in imports if m.startswith(("doffsim.demo", "doffsim.human"))}
        assert not raw, (path.name, raw)
    assert not {m for m in _runtime_imports(folder / "transfer.py")
                if m.startswith("doffsim.pipelines.support")}
    assert not {m for m in _runtime_imports(folder / "support.py")
                if m.startswith("doffsim.pipelines.transfer")}


def test_no_module_keeps_caches_of_its_own():
    """Compiled models, solves and maps live in a RunContext, not in module state."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "doffsim"
    # Memoised readers of the tables shipped with doffsim (read-only data files).
    tables = {root / "paths.py", root / "human" / "tables.py", root / "human" / "anthropometry.py"}
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        tree = ast.parse(text)
        if path not in tables:
            assert "functools.cache" not in text and "lru_cache" not in text, path
        for node in ast.walk(tree):
            if isinstance(node, ast.Global):
                raise AssertionError(f"{path}: global {node.names}")
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names]
                assert "copyreg" not in names and getattr(node, "module", "") != "copyreg", path
        for node in tree.body:  # module-level mutable containers
            if isinstance(node, (ast.Assign, ast.AnnAssign)):
                value = node.value
                if isinstance(value, (ast.Dict, ast.List, ast.Set)) or (
                        isinstance(value, ast.Call) and getattr(value.func, "id", "") in (
                            "dict", "OrderedDict", "list", "set")):
                    target = node.targets[0] if isinstance(node, ast.Assign) else node.target
                    name = getattr(target, "id", "")
                    # Constant tables are UPPER_CASE and never written to.
                    assert name == "__all__" or name.lstrip("_").isupper(), (path, name)
