# Talos stands on the floor, its feet fixed and its centre of mass kept above them, and
# moves a 5 cm cube carrying an ArUco marker from one table to another, reaching across
# with its right arm (as hpp_benchmark's pyrene problems, with static stability). Its head
# camera finds the marker, so that the cube is grasped where it is, not where the model says.
name: talos_box
robots:
  talos:
    urdf: package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf
    srdf: package://example-robot-data/robots/talos_data/srdf/talos.srdf  # grippers talos/left_gripper, talos/right_gripper
    root_joint: freeflyer
    root_bounds: {x: [-0.3, 0.3], y: [-0.3, 0.3], z: [0.8, 1.1]}
    balance: {feet: [left_sole_link, right_sole_link], mode: fixed_feet, com: relative}
    # the head held bowed (near its 0.785 rad limit) and turned 0.25 rad to the right, so
    # that its camera sees both tables; the grippers held open (-1 rad; 0 is closed); the
    # left arm stays in its reference posture
    locked_joints:
      head_1_joint: 0.78
      head_2_joint: -0.25
      gripper_left_joint: -1.0
      gripper_right_joint: -1.0
      arm_left_1_joint: 0.25847
      arm_left_2_joint: 0.173046
      arm_left_3_joint: -0.0002
      arm_left_4_joint: -0.525366
      arm_left_5_joint: 0
      arm_left_6_joint: 0
      arm_left_7_joint: 0.1
objects:
  box:
    shape: {type: box, size: [0.05, 0.05, 0.05]}
    mass: 0.1
    color: [0.9, 0.5, 0.1, 1]
    handles:
      # x axis down: grasped from above, at any turn about the vertical; 2 cm above the
      # centre, so that the palm stays 18 mm clear of the cube's top
      top: {pose: {xyz: [0, 0, 0.02], quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}, clearance: 0.05, symmetry: {free_rotation: x}}
    contact_surfaces:
      bottom: {polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]}
    markers:
      top: {dictionary: DICT_4X4_50, id: 3, size: 0.04, pose: {xyz: [0, 0, 0.025]}}  # 6.7 mm white border (one cell)
environment:
  floor:
    shape: {type: box, size: [3, 3, 0.02]}
    pose: {xyz: [0, 0, -0.011]}  # its top 1 mm below the contact polygon
    color: [0.7, 0.7, 0.7, 1]
    contact_surfaces:
      # where the robot stands only: the cube is not meant to be put down on the floor
      top: {polygon: [[-0.6, -0.6, 0.011], [0.25, -0.6, 0.011], [0.25, 0.6, 0.011], [-0.6, 0.6, 0.011]]}
  table_a:  # to the robot's right
    shape: {type: box, size: [0.4, 0.3, 0.04]}
    pose: {xyz: [0.5, -0.3, 0.759]}
    color: [0.55, 0.4, 0.3, 1]
    contact_surfaces:
      top: {polygon: [[-0.18, -0.13, 0.021], [0.18, -0.13, 0.021], [0.18, 0.13, 0.021], [-0.18, 0.13, 0.021]]}
  table_b:  # straight ahead, reached across the body
    shape: {type: box, size: [0.4, 0.3, 0.04]}
    pose: {xyz: [0.5, 0.1, 0.759]}
    color: [0.55, 0.4, 0.3, 1]
    contact_surfaces:
      top: {polygon: [[-0.18, -0.13, 0.021], [0.18, -0.13, 0.021], [0.18, 0.13, 0.021], [-0.18, 0.13, 0.021]]}
cameras:
  head:  # on the head's RGB-D optical frame, 6 cm ahead of it (the frame lies inside the
    # head's collision shell, which renders black) and pitched 0.4 rad further down: the
    # tables are 0.8 m below and ahead, the marker 60 px wide
    parent: talos/rgbd_rgb_optical_frame
    pose: {xyz: [0, 0, 0.06], rpy: [-0.4, 0, 0]}
    resolution: [1280, 960]
    fovy: 1.0
execution:
  # the hand hides the marker from the head camera in the last second of the approach
  # and while it closes; the cube does not move until it is held, so its last estimate
  # is kept meanwhile
  hold_time: 3.0
workspace: {lower: [-1, -1, 0], upper: [1, 1, 1.5]}
rules:
  - {gripper: talos/left_gripper, allow: false}
planner:
  # the thighs stand 12 mm apart: bending the legs to keep the centre of mass over the
  # feet would break the default 1 cm
  security_margin: 0.004
init:
  roots: {talos: {xyz: [0, 0, 1.019272]}}  # soles on the floor in the reference posture
  robots: {talos: half_sitting}
  objects: {box: {xyz: [0.45, -0.3, 0.805]}}
goal:
  objects: {box: {xyz: [0.45, 0.1, 0.805]}}
