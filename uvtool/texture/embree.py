"""A small ctypes binding of Intel Embree 4: a triangle scene and its packet
occlusion queries, for numba kernels to call without Python in between.

embreex, the package trimesh uses, wraps Embree per ray: its loop fills one
ray, calls ``rtcOccluded1`` and copies the answer, about 1 µs a ray whatever
the ray. Ambient occlusion traces tens of millions of rays, so uvtool builds
the scene itself and hands the address of ``rtcOccluded4``/``rtcOccluded8``
to a numba kernel (:mod:`uvtool.texture.occlusion`) that makes the rays and
reads the answers in place. The Embree library is the one embreex's wheel
ships (``pip install 'uvtool[ao]'``) or, failing that, one installed on the
system.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import glob
import os
import weakref

import numpy as np

from ..errors import MeshDataError

__all__ = ["Scene", "packet_function"]

_VP = ctypes.c_void_p
# enums of embree4/rtcore_*.h
_GEOMETRY_TRIANGLE = 0
_BUFFER_INDEX, _BUFFER_VERTEX = 0, 1
_FORMAT_UINT3, _FORMAT_FLOAT3 = 0x5003, 0x9003
_PROPERTY_NATIVE_RAY8 = 33
# One packet query: (const int* valid, RTCScene, RTCRayN* rays, RTCOccludedArguments* args or NULL).
PACKET = ctypes.CFUNCTYPE(None, _VP, _VP, _VP, _VP)


def _candidates() -> list[str]:
    """Paths where the Embree 4 library may be: beside embreex (auditwheel's
    ``embreex.libs``, delocate's ``.dylibs``, delvewheel's DLL folder), then the
    system's."""
    try:
        import embreex.rtcore_scene  # noqa: F401  (loads Embree and TBB, so their dependencies resolve)
    except ImportError:
        raise MeshDataError("ambient occlusion traces rays with Embree: pip install 'uvtool[ao]' (embreex)") from None
    import embreex
    pkg = os.path.dirname(embreex.__file__)
    found = []
    for folder in (pkg + ".libs", os.path.join(pkg, ".dylibs"), pkg):
        for pattern in ("libembree4*.so*", "libembree4*.dylib", "embree4*.dll"):
            found += sorted(glob.glob(os.path.join(folder, pattern)))
    system = ctypes.util.find_library("embree4")
    return found + ([system] if system else [])


@functools.cache
def _library() -> ctypes.CDLL:
    """The Embree 4 library with the signatures uvtool calls."""
    for path in _candidates():
        try:
            lib = ctypes.CDLL(path)
            break
        except OSError:
            continue
    else:
        raise MeshDataError("ambient occlusion needs the Embree 4 library, which embreex ships; "
                            "reinstall it: pip install --force-reinstall 'uvtool[ao]'")
    for name, res, args in [("rtcNewDevice", _VP, [ctypes.c_char_p]), ("rtcGetDeviceError", ctypes.c_int, [_VP]),
                            ("rtcGetDeviceProperty", ctypes.c_ssize_t, [_VP, ctypes.c_int]),
                            ("rtcNewScene", _VP, [_VP]),
                            ("rtcNewGeometry", _VP, [_VP, ctypes.c_int]),
                            ("rtcSetNewGeometryBuffer", _VP, [_VP, ctypes.c_int, ctypes.c_uint, ctypes.c_int,
                                                              ctypes.c_size_t, ctypes.c_size_t]),
                            ("rtcAttachGeometry", ctypes.c_uint, [_VP, _VP])] + [
            (name, None, [_VP]) for name in ("rtcCommitGeometry", "rtcReleaseGeometry", "rtcCommitScene",
                                              "rtcReleaseScene", "rtcReleaseDevice")]:
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    return lib


def packet_function(width: int) -> PACKET:
    """``rtcOccluded4`` or ``rtcOccluded8`` as a function pointer numba can call."""
    return PACKET(ctypes.cast(getattr(_library(), f"rtcOccluded{width}"), _VP).value)


def _release(lib: ctypes.CDLL, device: int, scene: int) -> None:
    lib.rtcReleaseScene(scene)
    lib.rtcReleaseDevice(device)


class Scene:
    """An Embree scene of one triangle mesh (float32; Embree's default, medium-quality BVH: a high-quality
    build costs more than it saves on an ambient-occlusion bake).

    Parameters
    ----------
    V : (n, 3) float
        Vertex positions.
    F : (m, 3) int
        Triangles (degenerate ones never hit).

    Attributes
    ----------
    handle : int
        The ``RTCScene`` pointer the packet functions take.
    width : int
        The packet width to trace with: 8 where the CPU has AVX, else 4.

    Raises
    ------
    MeshDataError
        If Embree is not installed or cannot build the scene.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray):
        lib = _library()
        device = lib.rtcNewDevice(None)
        if not device:
            raise MeshDataError("Embree could not start (rtcNewDevice failed)")
        scene = lib.rtcNewScene(device)
        self._finalizer = weakref.finalize(self, _release, lib, device, scene)
        geometry = lib.rtcNewGeometry(device, _GEOMETRY_TRIANGLE)
        for kind, fmt, data, ctype in ((_BUFFER_VERTEX, _FORMAT_FLOAT3, V, ctypes.c_float),
                                       (_BUFFER_INDEX, _FORMAT_UINT3, F, ctypes.c_uint32)):
            ptr = lib.rtcSetNewGeometryBuffer(geometry, kind, 0, fmt, 12, len(data))
            if len(data):
                np.ctypeslib.as_array(ctypes.cast(ptr, ctypes.POINTER(ctype)), (len(data), 3))[:] = data
        lib.rtcCommitGeometry(geometry)
        lib.rtcAttachGeometry(scene, geometry)
        lib.rtcReleaseGeometry(geometry)  # the scene holds it
        lib.rtcCommitScene(scene)
        if (code := lib.rtcGetDeviceError(device)) != 0:
            raise MeshDataError(f"Embree could not build the scene (error {code})")
        self.handle = scene
        self.width = 8 if lib.rtcGetDeviceProperty(device, _PROPERTY_NATIVE_RAY8) else 4
