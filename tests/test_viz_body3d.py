"""The parametric 3-D body: it matches the design, is closed, follows the kinematics, exports."""

from __future__ import annotations

import io
import json
import math
import struct

import numpy as np
import pytest

from caranx.body import body_points_world, body_profile
from caranx.errors import ParameterError
from caranx.presets import get_preset
from caranx.viz.body3d import GLTF_FROM_WORLD, BodyShape, body_mesh

trimesh = pytest.importorskip("trimesh")

N_VALUES = (1, 2, 4, 7)


def _fish(n: int):
    fish = get_preset("paper").fish
    return fish if n == fish.n_links else fish.with_links([fish.tail_length_m / n] * n)


def _random_pose(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)])
    return pose, rng.uniform(-0.5, 0.5, n)


@pytest.mark.parametrize("n", N_VALUES)
def test_rest_extents_are_the_designs(n: int) -> None:
    fish = _fish(n)
    prof = body_profile(fish)
    mesh = body_mesh(fish, BodyShape(pectoral_fins=False))
    v = mesh.vertices()
    ext = v.max(axis=0) - v.min(axis=0)
    max_depth = max(float(seg.depth_m.max()) for seg in prof.segments)
    max_width = max(float(seg.width_m.max()) for seg in prof.segments)
    assert ext[0] == pytest.approx(fish.body_length_m, abs=1e-12)
    assert ext[1] == pytest.approx(max_width, abs=1e-12)
    assert ext[2] == pytest.approx(max_depth, abs=1e-12)
    # the largest depth is the caudal fin span or the head depth, and it is centred on z = 0
    assert max_depth == pytest.approx(
        max(fish.caudal_fin.span_m, fish.head.depth_m, max(link.depth_m for link in fish.links))
    )
    assert v[:, 2].max() == pytest.approx(-v[:, 2].min(), abs=1e-12)
    # the nose is the head length ahead of joint 1, which is com_to_joint behind the CoM
    assert v[:, 0].max() == pytest.approx(fish.head.length_m - fish.head.com_to_joint_m)


@pytest.mark.parametrize("n", N_VALUES)
def test_parts_are_closed_and_outward_when_bent(n: int) -> None:
    rng = np.random.default_rng(n)
    fish = _fish(n)
    mesh = body_mesh(fish)
    assert [p.name for p in mesh.parts] == [
        "body",
        "caudal_fin",
        "pectoral_fin_right",
        "pectoral_fin_left",
    ]
    for pose, q in [(np.zeros(3), np.zeros(n)), _random_pose(rng, n)]:
        vert = mesh.vertices(pose, q)
        for part in mesh.parts:
            tm = trimesh.Trimesh(vert, mesh.part_faces(part.name), process=True)
            assert tm.is_watertight, part.name
            assert tm.is_winding_consistent, part.name
            assert tm.volume > 0, part.name  # outward normals


@pytest.mark.parametrize("n", N_VALUES)
def test_tube_volume_is_the_profiles(n: int) -> None:
    """The tube encloses the integral of its sections' areas, from the profile (independent)."""
    fish = _fish(n)
    shape = BodyShape(n_around=32, pectoral_fins=False)
    mesh = body_mesh(fish, shape)
    tube = mesh.part_faces("body")
    vert = mesh.vertices()
    vol = float(trimesh.Trimesh(vert, tube, process=False).volume)
    prof = body_profile(fish)
    s = np.linspace(0.0, prof.body_length_m, 200_001)
    h = prof.depth_at(s)
    w = prof.width_at(s)
    # along the caudal fin the tube keeps the peduncle depth (the fin plate is separate)
    root = prof.body_length_m - fish.caudal_fin.chord_m
    h = np.where(s > root, prof.depth_at(root), h)
    k = shape.n_around
    polygon_factor = 0.5 * k * math.sin(2 * math.pi / k) / math.pi  # inscribed polygon / ellipse
    expected = polygon_factor * np.trapezoid(np.pi * 0.25 * h * w, s)
    assert vol == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize("n", N_VALUES)
def test_pose_follows_the_kinematics(n: int) -> None:
    rng = np.random.default_rng(10 + n)
    fish = _fish(n)
    mesh = body_mesh(fish)
    pose, q = _random_pose(rng, n)
    vert = mesh.vertices(pose, q)
    pts = body_points_world(fish, pose, q)  # nose, joints 1..N, tail tip
    assert np.allclose(vert[0, :2], pts[0], atol=1e-12)  # the nose point of the tube
    for j in range(1, n + 1):  # the mitre ring of joint j is centred on joint j
        ring = vert[mesh.frame == n + j]
        assert ring.shape[0] > 0
        assert np.allclose(ring.mean(axis=0), [*pts[j], 0.0], atol=1e-12)
    # the caudal fin's tips (largest |z|) lie above and below the tail tip
    fin = vert[np.unique(mesh.part_faces("caudal_fin"))]
    tips = fin[np.abs(np.abs(fin[:, 2]) - 0.5 * fish.caudal_fin.span_m) < 1e-3]
    assert tips.shape[0] == 4  # two tips x two faces of the plate
    assert np.allclose(tips[:, :2].mean(axis=0), pts[-1], atol=1e-12)
    thickness = float(body_profile(fish).segments[-1].width_m[-1])
    assert np.allclose(np.linalg.norm(tips[:, :2] - pts[-1], axis=1), thickness / 2, atol=1e-12)


def test_moving_the_head_moves_the_body_rigidly() -> None:
    rng = np.random.default_rng(3)
    fish = _fish(4)
    mesh = body_mesh(fish)
    q = rng.uniform(-0.4, 0.4, 4)
    x, y, psi = 0.7, -0.3, 2.1
    a = mesh.vertices(np.zeros(3), q)
    b = mesh.vertices([x, y, psi], q)
    rot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    assert np.allclose(b[:, :2], a[:, :2] @ rot.T + [x, y], atol=1e-12)
    assert np.array_equal(b[:, 2], a[:, 2])
    assert mesh.volume_m3([x, y, psi], q) == pytest.approx(mesh.volume_m3(np.zeros(3), q))


def test_mirrored_angles_give_the_mirror_image() -> None:
    rng = np.random.default_rng(4)
    fish = _fish(4)
    mesh = body_mesh(fish)
    q = rng.uniform(-0.4, 0.4, 4)
    a = mesh.vertices(np.zeros(3), q) * [1.0, -1.0, 1.0]
    b = mesh.vertices(np.zeros(3), -q)

    def rows(x: np.ndarray) -> np.ndarray:
        r = np.round(x, 9) + 0.0
        return r[np.lexsort(r.T[::-1])]

    assert np.allclose(rows(a), rows(b), atol=1e-9)
    # bending to the right moves the tail tip to the fish's right (-y when heading +x)
    tip = body_points_world(fish, np.zeros(3), np.full(4, 0.2))[-1]
    fin = mesh.vertices(np.zeros(3), np.full(4, 0.2))[np.unique(mesh.part_faces("caudal_fin"))]
    assert tip[1] < 0 and fin[:, 1].mean() < 0


def _parse_glb(data: bytes) -> tuple[dict, bytes]:
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    offset, chunks = 12, {}
    while offset < len(data):
        size, kind = struct.unpack_from("<I4s", data, offset)
        chunks[kind] = data[offset + 8 : offset + 8 + size]
        offset += 8 + size
    return json.loads(chunks[b"JSON"]), chunks[b"BIN\x00"]


def test_glb_is_valid_gltf_with_one_node_per_part() -> None:
    fish = _fish(4)
    mesh = body_mesh(fish)
    q = np.radians([10.0, -5.0, 15.0, 20.0])
    data = mesh.glb_bytes(np.zeros(3), q)
    gltf, blob = _parse_glb(data)
    assert gltf["asset"]["version"] == "2.0"
    names = {node["name"] for node in gltf["nodes"] if "mesh" in node}
    assert names == {p.name for p in mesh.parts}
    # Every POSITION accessor decodes to the mesh's vertices of that part (float32).
    vert = mesh.vertices(np.zeros(3), q) @ GLTF_FROM_WORLD.T  # glTF is y-up
    assert np.allclose(GLTF_FROM_WORLD @ [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])  # world up is +Y
    assert np.linalg.det(GLTF_FROM_WORLD) == pytest.approx(1.0)  # a rotation, not a mirror
    n_tri = 0
    for m in gltf["meshes"]:
        for prim in m["primitives"]:
            acc = gltf["accessors"][prim["attributes"]["POSITION"]]
            view = gltf["bufferViews"][acc["bufferView"]]
            start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
            pos = np.frombuffer(blob, "<f4", acc["count"] * 3, start).reshape(-1, 3)
            assert np.allclose(pos.min(axis=0), acc["min"])
            assert np.allclose(pos.max(axis=0), acc["max"])
            # each decoded point is a vertex of the posed mesh, in glTF's axes
            d = np.min(np.linalg.norm(pos[:, None, :] - vert[None, :, :], axis=2), axis=1)
            assert d.max() < 1e-6
            n_tri += gltf["accessors"][prim["indices"]]["count"] // 3
    assert n_tri == mesh.n_faces
    scene = trimesh.load(io.BytesIO(data), file_type="glb")
    assert len(scene.geometry) == len(mesh.parts)


def test_stl_round_trip_is_closed_with_the_same_volume() -> None:
    fish = _fish(4)
    mesh = body_mesh(fish)
    q = np.radians([12.0, -8.0, 5.0, 25.0])
    loaded = trimesh.load(io.BytesIO(mesh.stl_bytes(np.zeros(3), q)), file_type="stl")
    assert len(loaded.faces) == mesh.n_faces
    assert loaded.is_watertight and loaded.is_winding_consistent
    assert loaded.volume == pytest.approx(mesh.volume_m3(np.zeros(3), q), rel=1e-5)


def test_export_writes_files(tmp_path) -> None:
    mesh = body_mesh(_fish(2))
    for name in ("fish.glb", "fish.stl"):
        path = mesh.export(tmp_path / name)
        assert path.stat().st_size > 1000
    with pytest.raises(ParameterError, match=r"\.glb or \.stl"):
        mesh.export(tmp_path / "fish.obj")


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(ParameterError, match="n_around"):
        BodyShape(n_around=4)
    with pytest.raises(ParameterError, match="caudal_notch"):
        BodyShape(caudal_notch=0.8)
    with pytest.raises(ParameterError, match="pectoral_span_m"):
        BodyShape(pectoral_span_m=-0.01)
    with pytest.raises(ParameterError, match="fish must be a FishDesign"):
        body_mesh("paper")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="q must have 4"):
        body_mesh(_fish(4)).vertices(np.zeros(3), np.zeros(3))
