"""Textures: rasterising UV layouts into texels, procedural solid textures,
normal maps, gutter filling and mip chains; ``bake(mesh, source)`` is the
stage's entry point (imported on first use: the glTF writer needs only
:mod:`uvtool.texture.tangents`, not the numba kernels)."""

__all__ = ["Baked", "bake"]


def __getattr__(name):
    if name in __all__:
        from . import stage

        return getattr(stage, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
