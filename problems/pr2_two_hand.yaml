# PR2 carries a 40 cm wide panel with both grippers, one on each of its vertical edges,
# from above one table to above another 2 m to its left, around a pillar standing
# between them: the arms and the panel form a closed kinematic chain, and the base must
# drive (the two-handed counterpart of pr2_boxes, as hpp_benchmark's
# pr2-manipulation-two-hand; here the panel has no contact surface: it is held all along).
name: pr2_two_hand
robots:
  pr2:
    urdf: package://example-robot-data/robots/pr2_description/urdf/pr2.urdf
    srdf: package://example-robot-data/robots/pr2_description/srdf/pr2_manipulation.srdf  # grippers pr2/l_gripper, pr2/r_gripper
    root_joint: planar  # x, y, yaw of base_footprint on the floor
    root_bounds: {x: [-1.0, 1.0], y: [-1.0, 3.0]}
    root_velocity: {linear: 0.5, angular: 0.8}
    # the head, the tilting laser and the torso held; the fingers held open. Each arm
    # keeps its 7 joints (the forearm and wrist rolls turn the grippers inward), the base
    # adds 3: the two grasps (12 rows) leave 5 free.
    locked_joints:
      torso_lift_joint: 0.1
      head_pan_joint: 0
      head_tilt_joint: 0.6
      laser_tilt_mount_joint: 0
      l_gripper_l_finger_joint: 0.54
      l_gripper_r_finger_joint: 0.54
      l_gripper_l_finger_tip_joint: 0
      l_gripper_r_finger_tip_joint: 0
      l_gripper_l_parallel_root_joint: 0
      l_gripper_r_parallel_root_joint: 0
      r_gripper_l_finger_joint: 0.54
      r_gripper_r_finger_joint: 0.54
      r_gripper_l_finger_tip_joint: 0
      r_gripper_r_finger_tip_joint: 0
      r_gripper_l_parallel_root_joint: 0
      r_gripper_r_parallel_root_joint: 0
objects:
  panel:  # no contact surface: it can only be held
    shape: {type: box, size: [0.06, 0.4, 0.2]}
    mass: 0.4
    color: [0.2, 0.5, 0.9, 1]
    handles:
      # on the +-y edges, 3 cm in: each gripper approaches along the panel's width (x axis
      # inward), its fingers closing on the panel's +-x faces
      left: {pose: {xyz: [0, 0.17, 0.04], quat: [0, 0, -0.7071067811865476, 0.7071067811865476]}, clearance: 0.06}
      right: {pose: {xyz: [0, -0.17, 0.04], quat: [0, 0, 0.7071067811865476, 0.7071067811865476]}, clearance: 0.06}
environment:
  table_a:  # in front of the robot's start
    shape: {type: box, size: [0.5, 0.8, 0.04]}
    pose: {xyz: [0.95, 0, 0.679]}
    color: [0.55, 0.4, 0.3, 1]
  table_b:  # 2 m to the left
    shape: {type: box, size: [0.5, 0.8, 0.04]}
    pose: {xyz: [0.95, 2.0, 0.679]}
    color: [0.55, 0.4, 0.3, 1]
  pillar:  # halfway, where the panel passes if the base drives straight
    shape: {type: cylinder, radius: 0.12, length: 1.6}
    pose: {xyz: [0.75, 1.0, 0.8]}
    color: [0.6, 0.6, 0.6, 1]
workspace: {lower: [-1.0, -1.0, 0.0], upper: [2.0, 3.0, 1.5]}
rules:  # each gripper its own edge
  - {gripper: pr2/l_gripper, handle: panel/left, allow: true}
  - {gripper: pr2/r_gripper, handle: panel/right, allow: true}
  - {allow: false}
states:  # both grippers on the panel all along
  - {pr2/l_gripper: panel/left, pr2/r_gripper: panel/right}
# Both grippers on their handles (inverse kinematics to 1e-11), the panel 20 cm above
# table_a; the goal is the same posture 2 m to the left, above table_b (a held panel goes
# where the arms take it: the goal gives the base and the joints too).
init:
  roots: {pr2: {xyz: [0, 0, 0]}}
  robots:
    pr2: &posture {l_shoulder_pan_joint: 0.596425764, l_shoulder_lift_joint: 0.399296107, l_upper_arm_roll_joint: 0.845231257, l_elbow_flex_joint: -1.294921556,
          l_forearm_roll_joint: 0.848993574, l_wrist_flex_joint: -1.250158047, l_wrist_roll_joint: -2.103946569,
          r_shoulder_pan_joint: -0.596426054, r_shoulder_lift_joint: 0.399295724, r_upper_arm_roll_joint: -0.845232166, r_elbow_flex_joint: -1.294921501,
          r_forearm_roll_joint: -0.84899277, r_wrist_flex_joint: -1.250157567, r_wrist_roll_joint: 2.103946124}
  objects: {panel: {xyz: [0.6, 0, 0.85]}}
goal:
  roots: {pr2: {xyz: [0, 2, 0]}}
  robots: {pr2: *posture}
  objects: {panel: {xyz: [0.6, 2, 0.85]}}
