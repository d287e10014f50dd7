"""Benchmark: ``sawyer-grasp plan --object pawn`` with Embree and with trimesh's pure fallback.

Each run is a fresh process (peak RSS is per process); the fallback is forced by hiding embreex
from trimesh. Prints seconds and peak MB of each. The fallback run takes a few minutes.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

_RUN = """
import sys, time
import trimesh.ray
trimesh.ray.has_embree = sys.argv[1] == "embree"
from sawyer_grasp_cli import main
t = time.perf_counter()
rc = main(["plan", "--object", "pawn", "--out", sys.argv[2]])
# VmHWM (this process's peak); ru_maxrss can carry the parent's size across exec on Linux
peak = int([l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]) / 1024
print(rc, time.perf_counter() - t, peak)
"""


def main() -> None:
    root = Path(__file__).resolve().parents[1]
    print("| plan --object pawn | seconds | peak MB |")
    print("|---|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for engine in ("embree", "fallback"):
            out = Path(tmp) / f"{engine}.json"
            run = subprocess.run(
                [sys.executable, "-c", _RUN, engine, str(out)],
                capture_output=True,
                text=True,
                cwd=root,
                check=True,
            )
            rc, seconds, peak = run.stdout.split()[-3:]
            assert rc == "0", run.stderr
            label = "embreex (Embree)" if engine == "embree" else "pure fallback (no embreex)"
            print(f"| {label} | {float(seconds):.1f} | {float(peak):.0f} |")


if __name__ == "__main__":
    main()
