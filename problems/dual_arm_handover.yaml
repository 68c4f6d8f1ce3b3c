# Two UR3 arms facing each other, 0.8 m apart, hand a 20 cm bar over: it starts on a table
# only the left arm reaches and must end on a table only the right arm reaches, so the
# left arm must give it to the right one in the air (a gripper-to-gripper handover).
name: dual_arm_handover
robots:
  left:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'left/gripper'
    joint_limits: &ur3_limits  # HPP's UR3 bounds; the lift limits keep the upper arm above z = 0
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
  right:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'right/gripper'
    base: {xyz: [0.8, 0, 0], rpy: [0, 0, 3.141592653589793]}
    joint_limits: *ur3_limits
objects:
  bar:
    shape: {type: box, size: [0.2, 0.04, 0.04]}
    mass: 0.1
    handles:
      # one handle near each end, both grasped from above (x axis down), the fingers closing
      # on the bar's +-y faces; 14 cm apart so that the two wrists clear each other
      left_end: {pose: {xyz: [-0.07, 0, 0], quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}, clearance: 0.025}
      right_end: {pose: {xyz: [0.07, 0, 0], quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}, clearance: 0.025}
    contact_surfaces:
      bottom: {polygon: [[-0.1, -0.02, -0.02], [-0.1, 0.02, -0.02], [0.1, 0.02, -0.02], [0.1, -0.02, -0.02]]}
# The bases stand at the tables' height. Every handle a gripper may hold is at least 0.65 m
# from the other arm's base when the bar lies on a table: beyond the ~0.58 m reach of a
# grasp from above at that height, so neither arm can do the job alone. Solid tops 1 mm
# below the contact polygons (z = 0), as in ur3_box_table, so that a placed bar does not
# touch them.
environment:
  left_table:
    shape: {type: box, size: [0.3, 0.2, 0.02]}
    pose: {xyz: [-0.05, 0.3, -0.011]}
    contact_surfaces:
      top: {polygon: [[-0.15, -0.1, 0.011], [0.15, -0.1, 0.011], [0.15, 0.1, 0.011], [-0.15, 0.1, 0.011]]}
  right_table:
    shape: {type: box, size: [0.3, 0.2, 0.02]}
    pose: {xyz: [0.85, -0.3, -0.011]}
    contact_surfaces:
      top: {polygon: [[-0.15, -0.1, 0.011], [0.15, -0.1, 0.011], [0.15, 0.1, 0.011], [-0.15, 0.1, 0.011]]}
rules:  # first match decides: each gripper holds the end on its own side only
  - {gripper: left/gripper, handle: bar/left_end, allow: true}
  - {gripper: right/gripper, handle: bar/right_end, allow: true}
  - {allow: false}
workspace: {lower: [-0.4, -0.6, -0.1], upper: [1.2, 0.6, 0.8]}
init:
  robots:
    left: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]
    right: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]
  objects: {bar: {xyz: [-0.05, 0.3, 0.02]}}
goal:
  objects: {bar: {xyz: [0.85, -0.3, 0.02]}}
