"""UVMesh and its checks: every way of building a mesh gets the same checks and messages."""

import dataclasses
import re

import numpy as np
import pytest

from sampeff.errors import InvalidMeshError, MissingUVError
from sampeff.mesh import (
    MAX_COORDINATE,
    MAX_UV_COORDINATE,
    MIN_SCALE,
    Reference,
    Texture,
    UVMesh,
    check_coordinate_range,
    check_face_texture,
    check_index_array,
    check_points,
    check_scorable_range,
    make_uvmesh,
)

V = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
F = [[0, 1, 2], [0, 2, 3]]
UV = [[0.0, 0], [1, 0], [1, 1], [0, 1]]


def arrays(**changes):
    """The fields of the unit square as UVMesh takes them, some replaced."""
    fields = dict(vertices=np.array(V), faces=np.array(F, dtype=np.int32), uv=np.array(UV),
                  uv_faces=np.array(F, dtype=np.int32),
                  face_texture=np.zeros(2, dtype=np.int32))  # fmt: skip
    fields.update(changes)
    return fields


def test_make_uvmesh_fills_the_defaults_and_converts_once():
    m = make_uvmesh(V, F, UV)
    assert (m.n_faces, m.n_vertices) == (2, 4)
    assert m.vertices.dtype == np.float64 and m.uv.dtype == np.float64
    # int32 indices: every index fits (at most 2**31 rows), half the bytes of int64
    assert m.faces.dtype == np.int32 and m.face_texture.dtype == np.int32
    assert m.uv_faces is m.faces  # one UV per vertex: one index array, checked once
    assert m.textures == (Texture("default"),) and m.source == "<arrays>"
    assert m.face_texture.tolist() == [0, 0]
    assert all(a.flags.c_contiguous for a in (m.vertices, m.faces, m.uv, m.face_texture))
    np.testing.assert_array_equal(m.vertices, np.array(V))


def test_uvmesh_from_array_likes_equals_make_uvmesh():
    """Lists handed to the dataclass are converted as make_uvmesh converts them."""
    listy = UVMesh(vertices=V, faces=F, uv=UV, uv_faces=F, face_texture=[0, 0],
                   n_polygons=np.int64(3), notes=["a note"])  # fmt: skip
    ref = make_uvmesh(V, F, UV, F, [0, 0], n_polygons=3, notes=["a note"])
    for name in ("vertices", "faces", "uv", "uv_faces", "face_texture"):
        a, b = getattr(listy, name), getattr(ref, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert listy.n_polygons == 3 and type(listy.n_polygons) is int
    assert listy.notes == ("a note",)


def test_well_formed_arrays_are_kept_without_a_copy():
    fields = arrays()
    m = UVMesh(**fields)
    assert m.vertices is fields["vertices"] and m.uv is fields["uv"]
    assert m.faces is fields["faces"] and m.face_texture is fields["face_texture"]
    # int64 (numpy's default) indices become int32 once, equal
    wide = arrays(faces=np.array(F, dtype=np.int64))
    m = UVMesh(**wide)
    assert m.faces.dtype == np.int32 and np.array_equal(m.faces, wide["faces"])


def test_index_arrays_are_int64_only_past_two_to_the_31_targets():
    from sampeff.mesh import check_index_array

    f = np.array([[0, 1, 2], [2**31 - 1, 0, 1]])
    assert check_index_array("faces", f, 2**31, "vertices").dtype == np.int32
    wide = check_index_array("faces", f + [1, 0, 0], 2**31 + 1, "vertices")
    assert wide.dtype == np.int64 and wide[1, 0] == 2**31  # kept exactly, no wrap-around


BAD = [
    (dict(faces=np.array(F) - 1), InvalidMeshError,
     "<arrays>: faces[0] = [-1, 0, 1] is out of range for vertices (4 rows); bad rows: 2"),
    (dict(uv_faces=np.array([[0, 1, 2], [0, 2, 4]])), InvalidMeshError,
     "<arrays>: uv_faces[1] = [0, 2, 4] is out of range for uv (4 rows); bad rows: 1"),
    (dict(uv_faces=np.array([[0, 1, 2]])), InvalidMeshError,
     "<arrays>: uv_faces: expected 2 rows (one per face), got 1"),
    (dict(vertices=np.array([[0.0, 0, 0], [1, 0, 0], [1, np.inf, 0], [0, 1, 0]])),
     InvalidMeshError, "<arrays>: vertices[2] = [1.0, inf, 0.0] is not finite; bad rows: 1"),
    (dict(uv=np.array([[0.0, 0], [1, 0], [np.nan, 1], [0, np.nan]])), InvalidMeshError,
     "<arrays>: uv[2] = [nan, 1.0] is not finite; bad rows: 2"),
    (dict(vertices=np.zeros((4, 2))), InvalidMeshError,
     "<arrays>: vertices: expected a numeric array of shape (n, 3), got float64 array of "
     "shape (4, 2)"),
    (dict(faces=np.array(F, dtype=float)), InvalidMeshError,
     "<arrays>: faces: expected an integer array of shape (n_faces, 3), got float64 array "
     "of shape (2, 3)"),
    (dict(face_texture=np.array([0, 1])), InvalidMeshError,
     "<arrays>: face_texture[1] = 1 is out of range for textures (1 entries); bad rows: 1"),
    (dict(face_texture=np.zeros(3, dtype=int)), InvalidMeshError,
     "<arrays>: face_texture: expected an integer array of shape (2,), got int64 array of "
     "shape (3,)"),
    (dict(textures=("t",)), InvalidMeshError,
     "<arrays>: textures: expected Texture objects, got 't'"),
    (dict(textures=(Texture("t", size=(0, 4)),)), InvalidMeshError,
     "<arrays>: texture 't': size must be two positive integers, got (0, 4)"),
    (dict(references=("a.mtl",)), InvalidMeshError,
     "<arrays>: references: expected Reference objects, got 'a.mtl'"),
    (dict(uv=np.zeros((0, 2))), MissingUVError,
     "<arrays>: no texture coordinates; sampeff needs a UV layout to score (try `sampeff "
     "unwrap`)"),
]  # fmt: skip


@pytest.mark.parametrize(("changes", "error", "message"), BAD)
def test_every_way_of_building_a_mesh_gets_the_same_error(changes, error, message):
    """The dataclass, make_uvmesh and dataclasses.replace of a good mesh: one message."""
    fields = arrays(**changes)
    with pytest.raises(error, match=f"^{re.escape(message)}$"):
        UVMesh(**fields)
    with pytest.raises(error, match=f"^{re.escape(message)}$"):
        make_uvmesh(**fields)
    good = make_uvmesh(**arrays())
    with pytest.raises(error, match=f"^{re.escape(message)}$"):
        dataclasses.replace(good, **changes)


def test_the_source_names_the_mesh_in_every_message():
    with pytest.raises(InvalidMeshError, match=r"^model\.obj: faces\[0\] = \[-1, 0, 1\] "):
        UVMesh(**arrays(faces=np.array(F) - 1), source="model.obj")


def test_make_uvmesh_without_uv_faces_needs_one_uv_per_vertex():
    with pytest.raises(InvalidMeshError, match=re.escape(
            "<arrays>: uv_faces omitted, so uv must have one row per vertex: expected 4 rows, "
            "got 3")):  # fmt: skip
        make_uvmesh(V, F, UV[:3])
    with pytest.raises(MissingUVError, match="no texture coordinates"):
        make_uvmesh(V, F, None)


def test_no_faces_is_a_mesh():
    m = make_uvmesh([[0.0, 0, 0]], np.zeros((0, 3), int), [[0.0, 0]])
    assert m.n_faces == 0 and m.faces.shape == (0, 3) and m.face_texture.shape == (0,)


def test_subset_and_replace_keep_a_checked_mesh():
    tex = (Texture("a", size=(8, 4)), Texture("b"))
    m = make_uvmesh(V, F, UV, F, [1, 0], tex)
    sub = m.subset([False, True])
    assert sub.faces.tolist() == [[0, 2, 3]] and sub.face_texture.tolist() == [0]
    assert sub.vertices is m.vertices and sub.textures == tex
    moved = m.replace(uv=np.array(UV) + 0.5)
    np.testing.assert_array_equal(moved.uv, np.array(UV) + 0.5)
    with pytest.raises(InvalidMeshError, match=r"face_texture\[0\] = 1 is out of range"):
        m.replace(textures=tex[:1])


def test_reference_names_what_it_is():
    kinds = {"mtllib": "material library", "buffer 0": "buffer", "map_Kd": "texture",
             "image 2": "texture"}  # fmt: skip
    for kind, what in kinds.items():
        assert Reference(kind, "x", "m.obj", "read").what == what


def test_check_points_and_index_arrays():
    assert check_points("uv", [[0, 0], [1, 0.5]], 2).dtype == np.float64
    with pytest.raises(InvalidMeshError, match=re.escape(
            "<arrays>: uv: expected a numeric array of shape (n, 2), got complex128 array of "
            "shape (1, 2)")):  # fmt: skip
        check_points("uv", [[1j, 0]], 2)
    # both sides of the range check
    assert check_index_array("faces", [[0, 1, 2]], 3, "vertices").tolist() == [[0, 1, 2]]
    with pytest.raises(InvalidMeshError, match=re.escape(
            "<arrays>: faces[1] = [3, 0, 1] is out of range for vertices (3 rows); bad rows: 1"
    )):  # fmt: skip
        check_index_array("faces", [[0, 1, 2], [3, 0, 1]], 3, "vertices")
    assert check_index_array("faces", [], 0, "vertices").shape == (0, 3)
    assert check_face_texture([0, 1], 2, 2, "textures").tolist() == [0, 1]
    with pytest.raises(InvalidMeshError, match=re.escape(
            "<arrays>: face_texture[0] = -1 is out of range for textures (2 entries); bad "
            "rows: 1")):  # fmt: skip
        check_face_texture([-1, 1], 2, 2, "textures")


def test_scorable_range_both_sides():
    tri = [[0, 1, 2]]
    uv = [[0.0, 0], [1, 0], [0, 1]]
    check_scorable_range(make_uvmesh([[0, 0, 0], [MAX_COORDINATE, 0, 0], [0, 1, 0]], tri, uv))
    with pytest.raises(InvalidMeshError, match=re.escape(
            "<arrays>: vertices[1] = [2e+60, 0.0, 0.0] is out of range: expected |values| <= "
            "1e+60 (rescale the mesh); bad rows: 1")):  # fmt: skip
        check_scorable_range(make_uvmesh([[0, 0, 0], [2e60, 0, 0], [0, 1, 0]], tri, uv))
    big_uv = np.array([[0.0, 0], [MAX_UV_COORDINATE, 0], [0, 1]])
    check_coordinate_range(np.eye(3), big_uv)
    big_uv[1, 0] *= 2
    with pytest.raises(InvalidMeshError, match=r"^<arrays>: uv\[1\] = \[2000000000000\.0, "):
        check_coordinate_range(np.eye(3), big_uv)
    check_coordinate_range(np.eye(3) * MIN_SCALE)
    with pytest.raises(InvalidMeshError, match=re.escape(
            "<arrays>: vertices: expected coordinates of magnitude 1e-60 or more, got none "
            "above 5e-61")):  # fmt: skip
        check_coordinate_range(np.eye(3) * MIN_SCALE / 2)
    check_coordinate_range(np.zeros((3, 3)))  # all zeros: measured as degenerate, not refused
