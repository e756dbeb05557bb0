"""The house in layers: imports point only down (import-linter's contract in pyproject.toml), no module
imports itself in a circle, and the lower layers run without MuJoCo, viser or pymavlink."""

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest
from helpers import ROOT


def _circles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iteratively)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], 0
    for root in sorted(graph.modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.find_modules_directly_imported_by(w)))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_no_module_imports_itself_through_a_circle():
    # every import counts, those inside functions too; only `if TYPE_CHECKING:` blocks are left out
    graph = grimp.build_graph("bmo3d", exclude_type_checking_imports=True)
    assert _circles(graph) == []


def test_the_circle_finder_finds_a_circle():
    graph = grimp.ImportGraph()
    for a, b in [("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d")]:
        graph.add_import(importer=a, imported=b)
    assert _circles(graph) == [["p.a", "p.b", "p.c"]]


def _lint_imports(cwd: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    env = {"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin", "HOME": str(cwd)}
    return subprocess.run([str(exe), "--no-cache"], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_the_import_contract_holds_and_fails_on_an_upward_import(tmp_path):
    copy = tmp_path / "tree"
    shutil.copytree(ROOT / "bmo3d", copy / "bmo3d", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    kept = _lint_imports(copy)
    assert kept.returncode == 0, kept.stdout[-3000:] + kept.stderr[-3000:]
    errors = copy / "bmo3d" / "algorithm" / "scoring.py"
    errors.write_text(errors.read_text() + "\nimport bmo3d.sim.world  # noqa: E402  (the algorithm reaching up)\n")
    broken = _lint_imports(copy)
    assert broken.returncode != 0
    assert "bmo3d.algorithm is not allowed to import bmo3d.sim" in broken.stdout
    assert "bmo3d.algorithm.scoring -> bmo3d.sim.world" in broken.stdout


def test_the_planner_and_a_loaded_mission_with_its_planner_load_neither_mujoco_nor_pymavlink():
    code = (
        "import sys\n"
        "import bmo3d.algorithm.planner\n"
        "from bmo3d.mission.load import builtin_missions, load_mission\n"
        "from bmo3d.mission.world import mission_planner, run_streams\n"
        "for name in builtin_missions():\n"
        "    mission = load_mission(name)\n"
        "    planner = mission_planner(mission, run_streams(mission.seed).radio)\n"
        "    assert planner.dim in (2, 3)\n"
        "print(sorted(m for m in ('mujoco', 'pymavlink', 'viser') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip() == "[]", out.stderr


def test_the_physics_package_does_not_read_missions():
    import ast

    sim_dir = ROOT / "bmo3d" / "sim"
    mission_modules = {"bmo3d.mission.schema", "bmo3d.mission.run", "bmo3d.mission.world", "bmo3d.algorithm.planner"}
    for path in sim_dir.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert node.module not in mission_modules, path.name
            elif isinstance(node, ast.Import):
                assert not {a.name for a in node.names} & mission_modules, path.name


def test_a_source_tree_finds_its_shipped_folders_at_the_top_of_the_repository(monkeypatch):
    import importlib.resources

    import bmo3d
    from bmo3d.core.shipped import shipped_dir

    if Path(bmo3d.__file__).resolve().parents[1] != ROOT:
        pytest.skip("bmo3d is imported from an installed wheel, not this source tree")

    def no_package(name):  # as in a source tree on PYTHONPATH: there is no bmo3d.missions package
        raise ModuleNotFoundError(name)

    monkeypatch.setattr(importlib.resources, "files", no_package)
    for name in ("models", "missions", "web"):
        assert shipped_dir(name) == ROOT / name
