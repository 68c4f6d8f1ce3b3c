"""URDF text prepared for MuJoCo: visuals dropped, meshes resolved, fixed links kept."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from manipulation.errors import ProblemError
from manipulation.simulation.urdf import prepared_urdf, urdf_spec
from manipulation.spec.resources import resolve_uri

UR3 = "package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf"
DAE = "package://example-robot-data/robots/ur_description/meshes/ur3/visual/base.dae"


def test_meshes_are_absolute_and_visuals_gone():
    urdf = resolve_uri(UR3, Path("."))
    root = ET.fromstring(prepared_urdf(urdf, "ur3"))
    assert root.find("link/visual") is None
    files = [m.get("filename") for m in root.iter("mesh")]
    assert files and all(Path(f).is_absolute() and Path(f).is_file() for f in files)
    assert root.find("mujoco/compiler").get("fusestatic") == "false"


def test_fixed_links_survive():
    spec = urdf_spec(resolve_uri(UR3, Path(".")), "ur3")
    names = {b.name for b in spec.bodies}
    assert {"tool0", "ee_link", "wrist_3_link"} <= names


def test_a_collision_mesh_mujoco_cannot_read_is_replaced_by_its_stl(tmp_path, monkeypatch):
    monkeypatch.setenv("MANIP_CACHE_DIR", str(tmp_path / "cache"))
    urdf = tmp_path / "thing.urdf"
    urdf.write_text(f"""<robot name="thing"><link name="base">
      <collision><geometry><mesh filename="{DAE}"/></geometry></collision></link></robot>""")
    (mesh,) = ET.fromstring(prepared_urdf(urdf, "robots.thing")).iter("mesh")
    converted = Path(mesh.get("filename"))
    assert converted.suffix == ".stl" and converted.is_relative_to(tmp_path / "cache")


def test_a_missing_mesh_is_a_located_error(tmp_path):
    urdf = tmp_path / "thing.urdf"
    urdf.write_text("""<robot name="thing"><link name="base">
      <collision><geometry><mesh filename="meshes/none.stl"/></geometry></collision></link></robot>""")
    with pytest.raises(ProblemError, match="none.stl"):
        prepared_urdf(urdf, "robots.thing")


def test_an_indefinite_inertia_keeps_its_diagonal_and_tiago_compiles():
    # TIAGo's antennas: products of inertia larger than the moments (a negative eigenvalue)
    tiago = resolve_uri("package://example-robot-data/robots/tiago_description/robots/tiago.urdf", Path("."))
    root = ET.fromstring(prepared_urdf(tiago, "tiago"))
    antenna = next(link for link in root.iter("link") if link.get("name") == "base_antenna_left_link")
    inertia = antenna.find("inertial/inertia")
    assert inertia.get("ixy") == "0" and float(inertia.get("ixx")) == pytest.approx(2.371e-08)
    arm = next(link for link in root.iter("link") if link.get("name") == "arm_1_link").find("inertial/inertia")
    assert float(arm.get("ixy")) != 0.0  # a definite tensor is kept whole
    assert urdf_spec(tiago, "tiago").compile() is not None
