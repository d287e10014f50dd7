"""Robust mesh loading and the bundled objects (pawn, nozzle, cube).

>>> import meshes
>>> pawn = meshes.load("pawn")
>>> pawn.mesh.is_watertight, pawn.name
(True, 'pawn')
"""

from meshes.loader import BUNDLED, LoadedMesh, RepairReport, bundled_path, clean_mesh, load
from meshes.proximity import SurfaceProjector

__all__ = [
    "BUNDLED",
    "LoadedMesh",
    "RepairReport",
    "SurfaceProjector",
    "bundled_path",
    "clean_mesh",
    "load",
]
