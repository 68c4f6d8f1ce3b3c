"""Meshes MuJoCo cannot decode (Collada) are converted to STL from coal's triangles, cached."""

from __future__ import annotations

from pathlib import Path

import coal
import mujoco
import numpy as np
import pytest

from manipulation.errors import ProblemError
from manipulation.simulation.meshes import mesh_triangles, mujoco_mesh, stl_bytes
from manipulation.simulation.urdf import urdf_spec
from manipulation.spec.resources import resolve_uri

DAE = "package://example-robot-data/robots/ur_description/meshes/ur3/visual/base.dae"
BAXTER = "package://example-robot-data/robots/baxter_description/urdf/baxter.urdf"


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MANIP_CACHE_DIR", str(tmp_path / "cache"))


def _mujoco_mesh_vertices(stl: Path) -> np.ndarray:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.add_mesh(name="m", file=str(stl))
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="m")
    model = spec.compile()
    # MuJoCo recentres a mesh on its centroid and rotates it to its inertia frame:
    # compare what does not depend on that, the distances between vertices
    return model.mesh_vert[: model.mesh_vertnum[0]]


def test_a_collada_mesh_becomes_an_stl_with_coals_triangles():
    dae = resolve_uri(DAE, Path("."))
    stl = mujoco_mesh(dae, "robots.ur3")
    assert stl.suffix == ".stl" and stl.is_file()
    vertices, triangles = mesh_triangles(dae, "x")
    bvh = coal.MeshLoader().load(str(dae), np.ones(3))
    assert len(triangles) == bvh.num_tris and len(vertices) == bvh.num_vertices
    assert stl.stat().st_size == 84 + 50 * len(triangles)
    # MuJoCo reads it, and the shape is coal's: the same extent along each principal axis
    mj = _mujoco_mesh_vertices(stl)
    used = vertices[np.unique(triangles)]
    ours = np.sort(np.linalg.svd(used - used.mean(0), compute_uv=False))
    theirs = np.sort(np.linalg.svd(mj - mj.mean(0), compute_uv=False))
    assert np.allclose(ours, theirs, rtol=0.05)


def test_the_conversion_is_cached_by_content(tmp_path):
    dae = resolve_uri(DAE, Path("."))
    first = mujoco_mesh(dae, "x")
    stamp = first.stat().st_mtime_ns
    assert mujoco_mesh(dae, "x") == first and first.stat().st_mtime_ns == stamp
    copy = tmp_path / "edited.dae"
    copy.write_bytes(dae.read_bytes().replace(b"</COLLADA>", b"<!-- edited --></COLLADA>"))
    assert mujoco_mesh(copy, "x") != first


def test_stl_and_obj_go_through_unchanged(tmp_path):
    stl = tmp_path / "a.stl"
    stl.write_bytes(stl_bytes(np.eye(3), np.array([[0, 1, 2]])))
    assert mujoco_mesh(stl, "x") == stl


def test_facet_normals_follow_the_right_hand_rule():
    data = stl_bytes(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]))
    normal = np.frombuffer(data[84:96], dtype="<f4")
    assert np.allclose(normal, [0, 0, 1])


def test_a_broken_mesh_is_a_located_error(tmp_path):
    bad = tmp_path / "broken.dae"
    bad.write_text("<COLLADA>not a mesh")
    with pytest.raises(ProblemError, match=r"robots.thing.*broken.dae"):
        mujoco_mesh(bad, "robots.thing")


def test_a_robot_with_collada_collision_meshes_builds_in_mujoco():
    spec = urdf_spec(resolve_uri(BAXTER, Path(".")), "robots.baxter")
    model = spec.compile()
    assert model.nmesh > 0 and model.nbody > 10
