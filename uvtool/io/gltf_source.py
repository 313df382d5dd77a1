"""The glTF document a mesh was read from, kept for writing it back losslessly
(:mod:`uvtool.io.gltf_edit`), and where each drawn primitive landed in the
flattened mesh: which faces repeat an earlier instance of the same primitive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh import Mesh, UVSet

__all__ = ["Primitive", "GltfSource"]


@dataclass(frozen=True)
class Primitive:
    """Where one drawn primitive landed in the flattened mesh.

    ``faces`` ``[face0, face1)`` and vertices ``[vertex0, vertex0 + vertices)``
    of :class:`~uvtool.mesh.Mesh` are primitive ``primitive`` of mesh ``mesh``,
    drawn by node ``node`` with ``world`` (4, 4); ``flipped``: winding reversed
    because that transform mirrors.
    """

    node: int
    mesh: int
    primitive: int
    face0: int
    face1: int
    vertex0: int
    vertices: int
    flipped: bool
    world: np.ndarray


@dataclass(frozen=True, eq=False)
class GltfSource:
    """The glTF document a mesh was read from, for writing it back losslessly.

    Attributes
    ----------
    doc : dict
        The parsed JSON, never modified.
    reader : _Reader
        Its buffers (all of them, read with the mesh) and accessor decoding.
    image_bytes : tuple of (bytes or None)
        Per image, the bytes of a URI image (None: it lives in a bufferView).
    primitives : tuple of Primitive
        In mesh face order.
    materials : tuple of (int or None)
        glTF material index of each of the mesh's materials (None: the default material).
    mesh : Mesh
        The mesh as read: what a command left equal to this was not changed.
    """

    doc: dict
    reader: object  # uvtool.io.gltf_read._Reader
    image_bytes: tuple
    primitives: tuple
    materials: tuple
    mesh: Mesh

    def first_instance_faces(self, faces: int) -> tuple[np.ndarray, np.ndarray]:
        """For each of the mesh's ``faces``: the same face of its primitive's first instance
        (itself when it is one), (faces,) int64; and (faces,) bool, whether its corners
        run the other way there (one instance's transform mirrors, the other's not)."""
        first, reversed_ = np.arange(faces), np.zeros(faces, dtype=bool)
        reps: dict = {}
        for p in self.primitives:
            rep = reps.setdefault((p.mesh, p.primitive), p)
            if rep is not p:
                first[p.face0 : p.face1] = np.arange(rep.face0, rep.face1)
                reversed_[p.face0 : p.face1] = p.flipped != rep.flipped
        return first, reversed_

    def repeated_faces(self, faces: int) -> np.ndarray:
        """(faces,) bool: faces of a later instance of a primitive that an earlier node
        already draws (written once, with the first instance's UVs and textures)."""
        return self.first_instance_faces(faces)[0] != np.arange(faces)

    def first_instances(self, mesh: Mesh) -> tuple[Mesh, np.ndarray]:
        """``mesh`` (read from this document) without the faces of later instances:
        the mesh of the faces ``keep`` (vertices compacted, no document), and ``keep``."""
        keep = np.flatnonzero(~self.repeated_faces(len(mesh.F)))
        used = np.unique(mesh.F[keep])
        remap = np.full(len(mesh.V), -1)
        remap[used] = np.arange(len(used))
        sub = Mesh(mesh.V[used], remap[mesh.F[keep]], tuple(UVSet(u.UV, u.FUV[keep]) for u in mesh.uv_sets),
                   mesh.N, mesh.FN[keep] if mesh.FN is not None else None, mesh.materials,
                   mesh.FM[keep] if mesh.FM is not None else None, name=mesh.name, source=mesh.source)
        return sub, keep

    def image_index(self, image) -> int | None:
        """The document's index of an image the reader made, or None."""
        for i, im in self.reader.images.items():
            if im is image:
                return i
        for (i, _), im in self.reader.ktx2_images.items():  # a KHR_texture_basisu texture: its fallback's index
            if im is image:
                return i
        return None
