"""Texture transforms: KHR_texture_transform against three.js's matrix, and conversions."""

import math

import numpy as np
import pytest

from uvtool import MeshDataError, TextureTransform
from uvtool.transforms import affine_matrix, apply_matrix, as_texture_transform, khr_matrix, khr_matrix_uv


def three_js_uv_transform(t: TextureTransform) -> np.ndarray:
    """three.js Matrix3.setUvTransform(tx, ty, sx, sy, rotation, 0, 0), composed as
    GLTFLoader's KHR_texture_transform support does for uniform scale."""
    c, s = math.cos(t.rotation), math.sin(t.rotation)
    sx, sy = t.scale
    return np.array([[sx * c, sx * s, t.offset[0]], [-sy * s, sy * c, t.offset[1]], [0, 0, 1]])


def test_khr_matrix_matches_three_js_for_uniform_scale():
    t = TextureTransform(offset=(0.1, 0.2), rotation=0.7, scale=(1.5, 1.5))
    np.testing.assert_allclose(khr_matrix(t), three_js_uv_transform(t))


def test_khr_rotation_quarter_turn():
    # Rotating UVs by +90 degrees in glTF's v-down space sends u=(1,0) to (0,-1).
    M = khr_matrix(TextureTransform(rotation=math.pi / 2))
    np.testing.assert_allclose(M @ [1, 0, 1], [0, -1, 1], atol=1e-12)


def test_uv_space_version_flips_v():
    t = TextureTransform(offset=(0.0, 0.25))
    # An offset of +0.25 in v_gltf moves uvtool's v down by 0.25.
    np.testing.assert_allclose(apply_matrix(np.array([[0.5, 0.5]]), khr_matrix_uv(t)), [[0.5, 0.25]])


@pytest.mark.parametrize("rot", [0.0, 30.0, -120.0])
def test_affine_to_khr_round_trip(rot):
    M = affine_matrix(scale=(2.0, 0.5), offset=(0.1, -0.3), rotate_deg=rot)
    t = as_texture_transform(M)
    np.testing.assert_allclose(khr_matrix_uv(t), M, atol=1e-12)


def test_projective_and_shear_are_refused():
    with pytest.raises(MeshDataError, match="projective"):
        as_texture_transform(np.array([[1, 0, 0], [0, 1, 0], [0.1, 0, 1.0]]))
    with pytest.raises(MeshDataError, match="shear"):
        as_texture_transform(np.array([[1, 0.5, 0], [0, 1, 0], [0, 0, 1.0]]))


def test_projective_apply_and_infinity():
    M = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 2.0]])
    np.testing.assert_allclose(apply_matrix(np.array([[1.0, 2.0]]), M), [[0.5, 1.0]])
    with pytest.raises(MeshDataError, match="infinity"):
        apply_matrix(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([[1, 0, 0], [0, 1, 0], [1, 0, 0.0]]))
