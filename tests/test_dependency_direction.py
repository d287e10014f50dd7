"""The analytic core never imports the simulator, gymnasium, torch, SB3 or ROS; no package
imports a higher layer, and no modules import each other in a circle."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

GRASPS = Path(__file__).resolve().parents[1] / "meshes" / "data" / "pawn_grasps.npz"

BLOCKED = ["pybullet", "pybullet_data", "gymnasium", "gym", "torch", "stable_baselines3", "rospy"]

SCRIPT = f"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {BLOCKED!r}:
            raise ImportError('blocked import of ' + name)
        return None
sys.meta_path.insert(0, Block())
import analytic_planner, analytic_planner.cli, analytic_planner.robust, analytic_planner.scoring
import meshes, meshes.generate
import analytic_planner.learned, analytic_planner.features
import vision.pipeline, vision.depth
print('ok')
"""


def test_core_imports_without_simulator_or_learning_stack() -> None:
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_blocker_really_blocks() -> None:
    script = SCRIPT.replace("import analytic_planner, ", "import pybullet, ")
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=False
    )
    assert out.returncode != 0
    assert "blocked import of pybullet" in out.stderr


def test_plan_and_score_run_without_gymnasium_or_pybullet(tmp_path: object) -> None:
    """The analytic-only commands, and the pure robot layer, load none of the simulator or
    learning stack (the replay's sim backend imports it only when it is used)."""
    script = SCRIPT.replace(
        "print('ok')",
        "import robot_core.robot, robot_core.sequence, hardware.calibration, robot_core.motion\n"
        "import hardware.replay, robot_core.trial_log, robot_core.outcome, hardware.cli\n"
        "from sawyer_grasp_cli import main\n"
        f"out = {str(tmp_path)!r} + '/c.json'\n"
        "assert main(['plan', '--object', 'cube', '--candidates', '60', '--mc-samples', '20',"
        " '--robust-samples', '5', '--out', out]) == 0\n"
        f"assert main(['score', '--object', 'pawn', '--grasps', {str(GRASPS)!r},"
        " '--robust-samples', '5', '--json']) == 0\n"
        "assert main(['show', out]) == 0\n"
        "print('ok')",
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().endswith("ok")


# ----------------------------------------------------------------------------- the layers
#: Packages by layer, lowest first: a module imports only from its own layer or below, at
#: import time or inside a function (an import under ``if TYPE_CHECKING`` counts too).
LAYERS = {
    "sawyer_grasp_common": 0,
    "meshes": 1,
    "vision": 2,
    "analytic_planner": 2,
    "robot_core": 2,
    "sawyer_grasp_env": 3,
    "hardware": 4,
    "agents": 4,
    "scaleout": 4,
    "sawyer_grasp_cli": 5,
}
ROOT = Path(__file__).resolve().parents[1]


def _imports(module_level: bool) -> dict[str, set[str]]:
    """Each of our modules' imports of our packages (the whole dotted names), at module
    level only or anywhere."""
    import ast

    out: dict[str, set[str]] = {}
    for package in LAYERS:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            tree = ast.parse(path.read_text(encoding="utf-8"))
            nodes = tree.body if module_level else list(ast.walk(tree))
            found: set[str] = set()
            for node in nodes:
                if isinstance(node, ast.Import):
                    found |= {a.name for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    found |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
            out[name] = {n for n in found if n.split(".")[0] in LAYERS}
    return out


def _upward(imports: dict[str, set[str]]) -> set[tuple[str, str]]:
    return {
        (mod, _known(imports, n))
        for mod, names in imports.items()
        for n in names
        if LAYERS[n.split(".")[0]] > LAYERS[mod.split(".")[0]]
    }


def _known(imports: dict[str, set[str]], name: str) -> str:
    """The longest prefix of ``name`` that is one of our modules."""
    while name not in imports and "." in name:
        name = name.rpartition(".")[0]
    return name


def test_no_module_imports_a_higher_layer() -> None:
    assert _upward(_imports(module_level=False)) == set()


def test_every_package_has_a_layer() -> None:
    """A new package gets a layer here, or the checks above would not see it."""
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")}
    assert packages == set(LAYERS)


def _circles(imports: dict[str, set[str]]) -> list[list[str]]:
    """Groups of modules that import each other, directly or around a loop (strongly
    connected components of more than one module)."""
    from scipy.sparse import lil_matrix
    from scipy.sparse.csgraph import connected_components

    graph = {m: {_known(imports, n) for n in names} - {m} for m, names in imports.items()}
    names = sorted(graph)
    index = {n: i for i, n in enumerate(names)}
    adjacency = lil_matrix((len(names), len(names)))
    for m, targets in graph.items():
        for t in targets & set(index):
            adjacency[index[m], index[t]] = 1
    _, labels = connected_components(adjacency, directed=True, connection="strong")
    groups: dict[int, list[str]] = {}
    for n, label in zip(names, labels, strict=True):
        groups.setdefault(int(label), []).append(n)
    return sorted(g for g in groups.values() if len(g) > 1)


def test_no_import_circle_at_import_time() -> None:
    assert _circles(_imports(module_level=True)) == []


def test_the_checker_sees_a_circle_and_an_upward_import() -> None:
    """The checks above could fail: a made-up upward import and circle are found."""
    fake = {"meshes.a": {"agents.b"}, "agents.b": {"meshes.a.x"}, "agents.c": {"agents.b"}}
    assert _upward(fake) == {("meshes.a", "agents.b")}
    assert _circles(fake) == [["agents.b", "meshes.a"]]
