"""The analytic core never imports the simulator, gymnasium, torch, SB3 or ROS."""

from __future__ import annotations

import subprocess
import sys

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
