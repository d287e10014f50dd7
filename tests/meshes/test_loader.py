"""Mesh loading: course-style defects are repaired, bad files give one clear error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

import meshes
from meshes.loader import clean_mesh


def write_defective_obj(mesh: trimesh.Trimesh, path: Path, rng: np.random.Generator) -> None:
    """Write ``mesh`` the way real course files come: inverted winding, unshared per-face
    vertices with colours, ``vn`` lines, and degenerate sliver components."""
    tri = mesh.triangles[:, ::-1]  # inverted winding
    lines = []
    for t in tri:
        for v in t:
            lines.append("v {:.9f} {:.9f} {:.9f} 0.5 0.5 0.5".format(*v))
    for n in -mesh.face_normals:
        lines.append("vn {:.6f} {:.6f} {:.6f}".format(*n))
    faces = [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(len(tri))]
    base = 3 * len(tri)
    for j in range(3):  # slivers: a zero-area triangle and a tiny flat triangle pair
        p = rng.uniform(-0.01, 0.01, 3) + mesh.bounds[1]
        offsets = np.array([[0, 0, 0], [1e-4, 0, 0], [2e-4, 0, 0], [0, 1e-4, 0]])
        lines += ["v {:.9f} {:.9f} {:.9f} 1 0 0".format(*(p + o)) for o in offsets]
        k = base + 4 * j
        faces += [f"f {k + 1} {k + 2} {k + 3}", f"f {k + 1} {k + 2} {k + 4}"]
    path.write_text("\n".join(lines + faces) + "\n")


@pytest.mark.parametrize("name", ["pawn", "nozzle", "cube"])
def test_course_defects_are_repaired(name: str, tmp_path: Path) -> None:
    original = meshes.load(name).mesh
    path = tmp_path / f"{name}_defective.obj"
    write_defective_obj(original, path, np.random.default_rng(0))
    raw = trimesh.load(path, force="mesh", process=False)
    assert not raw.is_watertight
    loaded = meshes.load(path)
    mesh, rep = loaded.mesh, loaded.report
    assert mesh.is_watertight and rep.watertight
    np.testing.assert_allclose(mesh.volume, original.volume, rtol=1e-6)  # outward: positive
    assert rep.inverted_bodies == 1
    assert rep.dropped_components >= 1
    assert rep.merged_vertices > 0
    # every face normal agrees with the outward normal of the same place on the original
    _, _, face = trimesh.proximity.closest_point(original, mesh.triangles_center)
    agree = np.sum(mesh.face_normals * original.face_normals[face], axis=1)
    assert np.all(agree > 0.99)
    assert "inverted" in rep.summary()


def test_cavity_inside_a_solid_faces_inward() -> None:
    outer = trimesh.creation.box((0.06, 0.06, 0.06))
    inner = trimesh.creation.box((0.02, 0.02, 0.02))
    inner.invert()  # wrongly wound as a solid: would add volume
    both = trimesh.util.concatenate([outer, inner])
    both.invert()  # and everything inside out
    mesh, rep = clean_mesh(both.vertices, both.faces)
    np.testing.assert_allclose(mesh.volume, 0.06**3 - 0.02**3, rtol=1e-9)
    assert rep.bodies == 2


@pytest.mark.parametrize(
    ("content", "suffix", "match"),
    [
        ("this is not a mesh\n", ".obj", "no triangles|not a readable"),
        ("", ".obj", "no triangles|not a readable"),
        ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", ".obj", "NaN"),
        ("v 0 0 0\n", ".txt", "expected a mesh file"),
    ],
)
def test_bad_files_give_one_clear_error(
    content: str, suffix: str, match: str, tmp_path: Path
) -> None:
    path = tmp_path / f"bad{suffix}"
    path.write_text(content)
    with pytest.raises(ValueError, match=match):
        meshes.load(path)


def test_missing_file_and_unknown_name() -> None:
    with pytest.raises(ValueError, match="not found"):
        meshes.load("/nonexistent/mesh.obj")
    with pytest.raises(ValueError, match="unknown bundled object"):
        meshes.bundled_path("queen")


def test_bundled_objects_match_the_course_descriptions() -> None:
    """Sizes and origins from the reference notes (cm), to within 3 mm."""
    expected = {
        "pawn": ((12.3, 8.4, 15.0), -6.4),
        "nozzle": ((17.1, 5.7, 7.4), -3.2),
        "cube": ((5.0, 5.0, 5.0), -2.5),
    }
    for name, (extents, bottom) in expected.items():
        loaded = meshes.load(name)
        mesh = loaded.mesh
        assert mesh.is_watertight and mesh.volume > 0
        np.testing.assert_allclose(mesh.extents * 100, extents, atol=0.3)
        np.testing.assert_allclose(mesh.bounds[0, 2] * 100, bottom, atol=0.05)
        assert len(loaded.sha256) == 64
    assert len(meshes.load("pawn").mesh.faces) > 5000


def test_generator_reproduces_the_bundled_meshes(tmp_path: Path) -> None:
    pytest.importorskip("manifold3d")
    from meshes.generate import main

    main(["--out", str(tmp_path)])
    for name in meshes.BUNDLED:
        fresh = trimesh.load(tmp_path / f"{name}.obj", force="mesh")
        shipped = meshes.load(name).mesh
        np.testing.assert_allclose(fresh.volume, shipped.volume, rtol=1e-6)
        np.testing.assert_allclose(fresh.bounds, shipped.bounds, atol=1e-6)


def test_interpenetrating_shells_are_both_solids() -> None:
    """Separate, overlapping shells (a CAD export without a boolean union) are not cavities."""
    block = trimesh.creation.box((0.06, 0.04, 0.04))
    tube = trimesh.creation.cylinder(radius=0.01, height=0.05)
    tube.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    tube.apply_translation((0.04, 0.0, 0.0))  # half inside the block, half sticking out
    tube.invert()  # and wound inside-out
    both = trimesh.util.concatenate([block, tube])
    mesh, rep = clean_mesh(both.vertices, both.faces)
    assert rep.bodies == 2 and rep.inverted_bodies == 1
    np.testing.assert_allclose(mesh.volume, block.volume + abs(tube.volume), rtol=1e-9)


def test_a_large_hole_is_closed_warned_about_and_refused_under_strict(tmp_path: Path) -> None:
    """A cylinder without its 32-edge cap: closed with a fan (the closed cylinder's volume and
    centre of mass), one warning naming the hole's size, and --strict refuses it."""
    import warnings

    from meshes.loader import OpenMeshWarning

    closed = trimesh.creation.cylinder(radius=0.03, height=0.05, sections=32)
    path = tmp_path / "open_cylinder.obj"
    keep = closed.face_normals[:, 2] < 0.9
    trimesh.Trimesh(closed.vertices, closed.faces[keep], process=False).export(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        loaded = meshes.load(path)
    [warning] = [w for w in caught if issubclass(w.category, OpenMeshWarning)]
    assert "1 hole(s) filled (32 edges)" in str(warning.message)
    assert loaded.mesh.is_watertight and loaded.report.hole_edges == (32,)
    assert loaded.mesh.volume == pytest.approx(closed.volume, rel=1e-6)  # OBJ keeps 8 digits
    np.testing.assert_allclose(loaded.mesh.center_mass, closed.center_mass, atol=1e-7)
    with pytest.raises(ValueError, match=r"the mesh is open: 1 hole\(s\) \(32 edges\)"):
        meshes.load(path, strict=True)


def _without_two_touching_fans(sphere: trimesh.Trimesh) -> np.ndarray:
    """The sphere's faces less the fans around two vertices whose rings share one vertex: a
    hole whose boundary passes twice through that vertex (a figure of eight)."""
    rings = [set(n) for n in sphere.vertex_neighbors]
    a = 0
    b = next(
        v
        for v in range(len(rings))
        if v != a and v not in rings[a] and len(rings[a] & rings[v]) == 1
    )
    return sphere.faces[~np.any((sphere.faces == a) | (sphere.faces == b), axis=1)]


def test_a_figure_of_eight_hole_is_closed_as_two_loops() -> None:
    """Two fans removed from a sphere, touching at one vertex: the boundary is one connected
    figure of eight of 5 + 6 edges (not a simple loop), closed as two fans, watertight."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    mesh, report = clean_mesh(sphere.vertices, _without_two_touching_fans(sphere))
    assert report.open_holes == () and sorted(report.hole_edges) == [5, 6]
    assert mesh.is_watertight and report.watertight
    # the lids are flat where the sphere bulged: slightly less volume, never more
    assert 0.99 * sphere.volume < mesh.volume < sphere.volume


def test_boundary_loops_split_at_a_repeated_vertex_and_odd_corners_are_refused() -> None:
    """The figure of eight 0-1-2-0-3-4-0 is two simple loops through 0; a corner with three
    boundary edges (only a non-manifold surface has one) cannot be closed by fans."""
    from meshes.loader import _simple_cycles

    eight = np.array([[0, 1], [1, 2], [0, 2], [0, 3], [3, 4], [0, 4]])
    cycles = _simple_cycles(eight)
    assert cycles is not None and sorted(sorted(c) for c in cycles) == [[0, 1, 2], [0, 3, 4]]
    square = np.array([[5, 6], [6, 7], [7, 8], [5, 8]])
    [loop] = _simple_cycles(square) or [[]]
    assert len(loop) == 4 and all(
        sorted((loop[n], loop[(n + 1) % 4])) in square.tolist() for n in range(4)
    )
    assert _simple_cycles(np.array([[0, 1], [1, 2], [0, 2], [0, 3]])) is None
