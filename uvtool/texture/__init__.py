"""Textures: rasterising UV layouts into texels, procedural solid textures,
gutter filling and mip chains (``uvtool bake``)."""
