# pr2_boxes (in problems/) with eyes: the head camera on the wide stereo pair's optical frame,
# the head (pan, tilt) free so that a gaze task keeps the box in view, and an ArUco marker on
# the box's top, so that the box is grasped where it is, not where the model says
# (docs/execution.md).
name: pr2_boxes_camera
robots:
  pr2:
    urdf: package://example-robot-data/robots/pr2_description/urdf/pr2.urdf
    srdf: package://example-robot-data/robots/pr2_description/srdf/pr2_manipulation.srdf  # grippers pr2/l_gripper, pr2/r_gripper
    root_joint: planar  # x, y, yaw of base_footprint on the floor
    root_bounds: {x: [-1.0, 1.0], y: [-1.0, 3.0]}
    root_velocity: {linear: 0.5, angular: 0.8}
    # the tilting laser, the torso and the continuous forearm and wrist rolls held; the
    # fingers held open. Each arm keeps 5 joints, the base adds 3: a grasp (6 rows) leaves
    # 2 free. The head's pan and tilt are the gaze's.
    locked_joints:
      torso_lift_joint: 0.1
      laser_tilt_mount_joint: 0
      l_forearm_roll_joint: 0
      l_wrist_roll_joint: 0
      r_forearm_roll_joint: 0
      r_wrist_roll_joint: 0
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
  box:
    shape: {type: box, size: [0.06, 0.06, 0.16]}
    mass: 0.2
    color: [0.2, 0.5, 0.9, 1]
    handles:
      # grasped from the side along the box's x axis, the fingers closing on its +-y
      # faces (rolled, they would cut its edges), 11 cm above the table so that they
      # clear it
      side: {pose: {xyz: [0, 0, 0.03]}, clearance: 0.06}
    contact_surfaces:
      bottom: {polygon: [[-0.03, -0.03, -0.08], [-0.03, 0.03, -0.08], [0.03, 0.03, -0.08], [0.03, -0.03, -0.08]]}
    markers:
      top: {dictionary: DICT_4X4_50, id: 3, size: 0.05, pose: {xyz: [0, 0, 0.08]}}  # 5 mm white border
environment:
  table_a:  # in front of the robot's start
    shape: {type: box, size: [0.5, 0.8, 0.04]}
    pose: {xyz: [0.95, 0, 0.679]}
    color: [0.55, 0.4, 0.3, 1]
    contact_surfaces:
      top: {polygon: [[-0.23, -0.38, 0.021], [0.23, -0.38, 0.021], [0.23, 0.38, 0.021], [-0.23, 0.38, 0.021]]}
  table_b:  # 2 m to the left
    shape: {type: box, size: [0.5, 0.8, 0.04]}
    pose: {xyz: [0.95, 2.0, 0.679]}
    color: [0.55, 0.4, 0.3, 1]
    contact_surfaces:
      top: {polygon: [[-0.23, -0.38, 0.021], [0.23, -0.38, 0.021], [0.23, 0.38, 0.021], [-0.23, 0.38, 0.021]]}
workspace: {lower: [-1.0, -1.0, 0.0], upper: [2.0, 3.0, 1.5]}
rules:
  - {gripper: pr2/l_gripper, allow: false}  # one arm is enough; halves the graph
init:
  roots: {pr2: {xyz: [0, 0, 0]}}
  robots:
    pr2: {head_tilt_joint: 0.6, l_shoulder_lift_joint: 1.2, l_elbow_flex_joint: -2.0, l_shoulder_pan_joint: 1.5, l_wrist_flex_joint: -1.0,
          r_shoulder_lift_joint: 1.2, r_elbow_flex_joint: -2.0, r_shoulder_pan_joint: -1.5, r_wrist_flex_joint: -1.0}
  objects: {box: {xyz: [0.85, -0.1, 0.78]}}
goal:
  objects: {box: {xyz: [0.85, 2.1, 0.78]}}
cameras:
  head:  # the table 0.95 m ahead and 0.7 m below the head: the marker about 60 px wide
    parent: pr2/wide_stereo_optical_frame
    pose: {xyz: [0, 0, 0]}
    resolution: [1280, 960]
    fovy: 0.5
execution:
  vision: true
  # the approach turns the base away from the box, and the hand covers the marker while it
  # closes: the box does not move until it is held, so its last estimate holds meanwhile
  hold_time: 6
