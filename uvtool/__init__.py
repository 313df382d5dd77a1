"""uvtool: texture coordinates for triangle meshes.

One entry point per stage, each taking and returning a :class:`Mesh`::

    import uvtool
    mesh = uvtool.read_mesh("spot.obj")
    topo = uvtool.topology(mesh)                      # built once, shared by the stages
    cube = uvtool.project(mesh, "cubemap", layout="cross")
    flat = uvtool.unwrap(mesh, "auto", topo=topo)      # .mesh, .report
    report = uvtool.analyze(flat.mesh).report
    baked = uvtool.bake(flat.mesh, "marble", resolution=1024)
    uvtool.write_mesh(baked.mesh, "spot.glb")

Names are imported on first use, so ``import uvtool`` (and ``uvtool --help``)
stays fast: numba, scipy, libigl and xatlas load only when a stage needs them.
"""

from ._version import __version__
from .errors import GateFailed, MeshDataError, MeshReadError, MeshWriteError, UVToolError, UVToolWarning

# name -> module that defines it (imported on first access; the stage packages
# are named apart from their entry points: projection/project, unwrapping/unwrap,
# texture/bake, metrics/analyze, connectivity/topology)
_LAZY = {
    "Mesh": "mesh",
    "UVSet": "mesh",
    "Material": "mesh",
    "Image": "mesh",
    "Sampler": "mesh",
    "TextureTransform": "mesh",
    "read_mesh": "io",
    "write_mesh": "io",
    "topology": "connectivity",
    "Topology": "connectivity",
    "mesh_info": "metrics.info",
    "project": "projection",
    "Projected": "projection",
    "unwrap": "unwrapping",
    "repack": "unwrapping",
    "Unwrapped": "unwrapping",
    "UnwrapOptions": "unwrapping",
    "split_seams": "seams",
    "SeamSplit": "seams",
    "split_vertices": "seams",
    "Split": "seams",
    "uv_charts": "seams",
    "Charts": "seams",
    "analyze": "metrics",
    "Analysis": "metrics",
    "bake": "texture",
    "Baked": "texture",
}

__all__ = ["__version__", "UVToolError", "MeshReadError", "MeshWriteError", "MeshDataError", "GateFailed",
           "UVToolWarning", *_LAZY]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'uvtool' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
