# A UR3 un-stacks a tower of three 4 cm cubes (cube_a at the bottom, cube_b, cube_c on
# top) onto the table: the order matters, a cube can only be taken from the top (the
# gripper approaches a cube from above, where the next one sits). ur3_tower.yaml builds it. The top face of each cube is a contact surface, so a cube can be
# placed on another; the placement rules keep the supports in one order (cube_a on the
# table only, cube_b on cube_a, cube_c on cube_a or cube_b), so that no two placements
# depend on each other and every placement is solved by substitution.
name: ur3_tower_unstack
robots:
  ur3:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'ur3/gripper'
    joint_limits:
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
objects:
  cube_a: &cube
    shape: {type: box, size: [0.04, 0.04, 0.04]}
    mass: 0.1
    handles:
      handle:  # x axis points down: approach from above
        pose: {quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}
        clearance: 0.025
    contact_surfaces:
      bottom: {polygon: [[-0.02, -0.02, -0.02], [-0.02, 0.02, -0.02], [0.02, 0.02, -0.02], [0.02, -0.02, -0.02]], support: false}
      top: {polygon: [[-0.02, -0.02, 0.02], [0.02, -0.02, 0.02], [0.02, 0.02, 0.02], [-0.02, 0.02, 0.02]], rest: false}
  cube_b: *cube
  cube_c: *cube
environment:
  table:
    shape: {type: box, size: [0.6, 0.8, 0.02]}
    pose: {xyz: [0.2, 0.0, -0.011]}
    contact_surfaces:
      top: {polygon: [[-0.1, -0.3, 0.011], [0.25, -0.3, 0.011], [0.25, 0.3, 0.011], [-0.1, 0.3, 0.011]]}
rules:
  - {object: cube_a, support: 'cube_.*/top', allow: false}
  - {object: cube_b, support: cube_c/top, allow: false}
workspace: {lower: [-1, -1, -0.1], upper: [1, 1, 1]}
init:
  robots: {ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]}
  objects:
    cube_a: {xyz: [0.25, 0.0, 0.02]}
    cube_b: {xyz: [0.25, 0.0, 0.06]}
    cube_c: {xyz: [0.25, 0.0, 0.10]}
goal:
  objects:
    cube_a: {xyz: [0.2, -0.15, 0.02]}
    cube_b: {xyz: [0.3, -0.15, 0.02]}
    cube_c: {xyz: [0.3, 0.15, 0.02]}
