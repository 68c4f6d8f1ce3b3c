# ur3_box_table (in problems/) with eyes: a fixed camera over the table and an ArUco marker
# on the box's top, so that recovery can see where the box is (docs/recovery.md).
name: ur3_box_table_camera
robots:
  ur3:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'ur3/gripper'
    joint_limits:
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
objects:
  box:
    shape: {type: box, size: [0.04, 0.04, 0.04]}
    mass: 0.1
    handles:
      handle:  # x axis points down: approach from above
        pose: {quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}
        clearance: 0.025
    contact_surfaces:
      bottom: {polygon: [[-0.02, -0.02, -0.02], [-0.02, 0.02, -0.02], [0.02, 0.02, -0.02], [0.02, -0.02, -0.02]]}
    markers:
      top: {dictionary: DICT_4X4_50, id: 3, size: 0.032, pose: {xyz: [0, 0, 0.02]}}  # 4 mm white border
environment:
  table:
    shape: {type: box, size: [0.6, 0.8, 0.02]}
    pose: {xyz: [0.2, 0.0, -0.011]}
    contact_surfaces:
      top: {polygon: [[-0.1, -0.3, 0.011], [0.25, -0.3, 0.011], [0.25, 0.3, 0.011], [-0.1, 0.3, 0.011]]}
cameras:
  scene:  # looks at (0.28, 0, 0) from 0.69 m, 41 deg below the horizontal
    pose: {xyz: [0.8, 0, 0.45], rpy: [-2.2842, 0, 1.5707963267948966]}
    resolution: [640, 480]
    fovy: 0.8
workspace: {lower: [-1, -1, -0.1], upper: [1, 1, 1]}
init:
  robots: {ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]}
  objects: {box: {xyz: [0.2, 0.0, 0.02]}}
goal:
  objects: {box: {xyz: [0.3, 0.1, 0.02]}}
