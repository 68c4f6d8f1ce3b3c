# hpp_benchmark's construction-set: two UR3 arms assemble two spheres onto the two
# magnets of a cylinder. The magnets are grippers carried by the cylinders (from their
# SRDF); the spheres' 'magnet' handles leave their rotation free (position-only mask).
# HPP's placement is written by hand there (object frame at z = 0.025, level, free x, y,
# yaw): here the same as a contact polygon 0.025 m below each object's frame on a ground
# surface at z = 0. 'states' are the nine states of construction-set-mrrt's rules (one
# assembly sequence); without it the graph has every admissible set of grasps.
name: construction_set
robots:
  r0:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'r0/gripper'
    base: {xyz: [-0.25, 0, 0]}
    joint_limits: &ur3_limits
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
  r1:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
    base: {xyz: [0.25, 0, 0], rpy: [0, 0, 3.141592653589793]}
    joint_limits: *ur3_limits
objects:
  sphere0: &sphere
    urdf: package://hpp_environments/urdf/construction_set/sphere.urdf
    srdf: package://hpp_environments/srdf/construction_set/sphere.srdf  # handles 'handle', 'magnet'
    mass: 0.05
    color: [0.9, 0.2, 0.2, 1.0]
    contact_surfaces:
      bottom: {polygon: [[-0.005, -0.005, -0.025], [-0.005, 0.005, -0.025], [0.005, 0.005, -0.025], [0.005, -0.005, -0.025]], support: false}
  sphere1: *sphere
  cylinder0: &cylinder
    urdf: package://hpp_environments/urdf/construction_set/cylinder_08.urdf
    srdf: package://hpp_environments/srdf/construction_set/cylinder_08.srdf  # handle 'handle', grippers 'magnet0', 'magnet1'
    mass: 0.05
    color: [0.2, 0.4, 0.9, 1.0]
    contact_surfaces:
      bottom: {polygon: [[-0.04, -0.005, -0.025], [-0.04, 0.005, -0.025], [0.04, 0.005, -0.025], [0.04, -0.005, -0.025]], support: false}
  cylinder1: *cylinder
environment:
  ground:
    urdf: package://hpp_environments/urdf/construction_set/ground.urdf
    contact_surfaces:
      top: {polygon: [[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]]}
states:  # construction-set-mrrt: every other gripper holds nothing
  - {}
  - {r0/gripper: sphere0/handle}
  - {r0/gripper: sphere0/handle, r1/gripper: cylinder0/handle}
  - {r0/gripper: sphere0/handle, r1/gripper: cylinder0/handle, cylinder0/magnet0: sphere0/magnet}
  - {r1/gripper: cylinder0/handle, cylinder0/magnet0: sphere0/magnet}
  - {r0/gripper: sphere1/handle, r1/gripper: cylinder0/handle, cylinder0/magnet0: sphere0/magnet}
  - {r0/gripper: sphere1/handle, r1/gripper: cylinder0/handle, cylinder0/magnet0: sphere0/magnet, cylinder0/magnet1: sphere1/magnet}
  - {r1/gripper: cylinder0/handle, cylinder0/magnet0: sphere0/magnet, cylinder0/magnet1: sphere1/magnet}
  - {cylinder0/magnet0: sphere0/magnet, cylinder0/magnet1: sphere1/magnet}
workspace: {lower: [-1, -1, -0.1], upper: [1, 1, 1]}
init:
  robots:
    r0: &arm [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]
    r1: *arm
  objects:
    sphere0: {xyz: [0.0, -0.08, 0.025]}
    sphere1: {xyz: [-0.05, -0.16, 0.025]}
    cylinder0: {xyz: [0.45, -0.16, 0.025]}
    cylinder1: {xyz: [0.5, -0.08, 0.025]}
goal:
  robots: {r0: *arm, r1: *arm}
  objects:
    sphere0: {xyz: [-0.06202136144745322, -0.15, 0.025], quat: [0.7071067811865476, 0, -0.7071067811865476, 0]}
    sphere1: {xyz: [0.06202136144745322, -0.15, 0.025], quat: [0.7071067811865476, 0, 0.7071067811865476, 0]}
    cylinder0: {xyz: [0.0, -0.15, 0.025]}
    cylinder1: {xyz: [0.5, -0.08, 0.025]}
planner:
  security_margin: 0.02  # hpp_benchmark's SecurityMargins (0 between a gripper and what it holds)
