"""Ray casting: chunked first hits agree with one trimesh call and stay bounded in memory."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh

import meshes
from meshes.rays import RayLimits, first_hits


def _rays(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = mesh.centroid - 0.3 * d + 0.01 * rng.standard_normal((n, 3))
    return o, d


def test_chunks_give_the_same_hits_as_one_call() -> None:
    mesh = meshes.load("nozzle").mesh
    o, d = _rays(mesh, 500, np.random.default_rng(0))
    loc, ray, tri = mesh.ray.intersects_location(o, d, multiple_hits=False)
    hits = first_hits(mesh, o, d, RayLimits(fallback_pairs=7 * len(mesh.faces), embree_rays=7))
    np.testing.assert_array_equal(np.flatnonzero(hits.hit), np.sort(ray))
    np.testing.assert_allclose(hits.points[ray], loc)
    np.testing.assert_array_equal(hits.faces[ray], tri)
    assert hits.hit.sum() > 400  # most rays aim at the object


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="peak memory via /proc (Linux)")
def test_the_pure_fallback_is_correct_and_bounded_in_memory() -> None:
    """Without Embree, 4,000 long rays on the 12k-face pawn: unchunked, trimesh pairs each with
    most triangles (tens of GB); chunked, the process stays under 1 GB. The address space is
    capped (8 GB of address space) so a regression fails with MemoryError instead of swapping."""
    script = textwrap.dedent(
        """
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))
        import numpy as np, trimesh.ray, warnings
        trimesh.ray.has_embree = False
        import meshes
        from meshes.rays import first_hits, uses_embree
        mesh = meshes.load("pawn").mesh
        assert not uses_embree(mesh)
        rng = np.random.default_rng(1)
        d = rng.standard_normal((4000, 3)); d /= np.linalg.norm(d, axis=1, keepdims=True)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            hits = first_hits(mesh, mesh.centroid - 0.3 * d, d)
        assert any("embreex is not installed" in str(w.message) for w in caught)
        # VmHWM: this process's peak. (ru_maxrss would carry the forking pytest process's
        # size across exec on Linux.)
        hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0]
        print(int(hits.hit.sum()), int(hwm.split()[1]) // 1024)
        """
    )
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=600, check=False
    )
    assert run.returncode == 0, run.stderr[-2000:]
    n_hit, peak_mb = map(int, run.stdout.split())
    assert n_hit == 4000  # every ray starts outside and aims through the centroid
    assert peak_mb < 1024, peak_mb
