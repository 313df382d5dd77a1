"""uvtool: texture coordinates for triangle meshes.

Public API::

    from uvtool import read_mesh, write_mesh, Mesh, UVSet
    mesh = read_mesh("spot.obj")
    write_mesh(mesh, "spot.glb")
"""

from ._version import __version__
from .errors import GateFailed, MeshDataError, MeshReadError, MeshWriteError, UVToolError, UVToolWarning
from .info import mesh_info
from .io import read_mesh, write_mesh
from .mesh import Image, Material, Mesh, Sampler, TextureTransform, UVSet
from .seams import Charts, Split, split_vertices, uv_charts
from .topology import Topology, topology

__all__ = [
    "__version__",
    "UVToolError",
    "MeshReadError",
    "MeshWriteError",
    "MeshDataError",
    "GateFailed",
    "UVToolWarning",
    "Mesh",
    "UVSet",
    "Material",
    "Image",
    "Sampler",
    "TextureTransform",
    "read_mesh",
    "write_mesh",
    "mesh_info",
    "topology",
    "Topology",
    "split_vertices",
    "Split",
    "uv_charts",
    "Charts",
]
