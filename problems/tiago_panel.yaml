# Tiago on its planar base drills 6 holes in a 3 m panel held by a fixture: two groups of
# three, 2.4 m apart, wider than the arm's reach, so the base drives between them. The
# panel is where the model says only to within centimetres: its ArUco markers let the
# fixed cameras behind the robot localize it before the holes are visited.
name: tiago_panel
robots:
  tiago:
    urdf: package://example-robot-data/robots/tiago_description/robots/tiago.urdf
    srdf: tiago.srdf  # none in example-robot-data: the adjacent pairs, see its header
    root_joint: planar
    root_bounds: {x: [-0.5, 0.6], y: [-1.8, 1.8]}
    root_velocity: {linear: 0.5, angular: 0.8}
    # the head, the wheels (the base is driven as a planar joint) and the fingers held; the
    # torso and the 7 arm joints plan with the base
    locked_joints:
      head_1_joint: 0
      head_2_joint: 0
      wheel_left_joint: 0
      wheel_right_joint: 0
      hand_index_abd_joint: 0
      hand_index_virtual_1_joint: 0
      hand_index_flex_1_joint: 0
      hand_index_virtual_2_joint: 0
      hand_index_flex_2_joint: 0
      hand_index_virtual_3_joint: 0
      hand_index_flex_3_joint: 0
      hand_index_joint: 0
      hand_little_abd_joint: 0
      hand_little_virtual_1_joint: 0
      hand_little_flex_1_joint: 0
      hand_little_virtual_2_joint: 0
      hand_little_flex_2_joint: 0
      hand_little_virtual_3_joint: 0
      hand_little_flex_3_joint: 0
      hand_middle_abd_joint: 0
      hand_middle_virtual_1_joint: 0
      hand_middle_flex_1_joint: 0
      hand_middle_virtual_2_joint: 0
      hand_middle_flex_2_joint: 0
      hand_middle_virtual_3_joint: 0
      hand_middle_flex_3_joint: 0
      hand_mrl_joint: 0
      hand_ring_abd_joint: 0
      hand_ring_virtual_1_joint: 0
      hand_ring_flex_1_joint: 0
      hand_ring_virtual_2_joint: 0
      hand_ring_flex_2_joint: 0
      hand_ring_virtual_3_joint: 0
      hand_ring_flex_3_joint: 0
      hand_thumb_abd_joint: 0
      hand_thumb_virtual_1_joint: 0
      hand_thumb_flex_1_joint: 0
      hand_thumb_virtual_2_joint: 0
      hand_thumb_flex_2_joint: 0
      hand_thumb_joint: 0
grippers:
  tiago/drill:
    # the drill's tip 30 cm out of the flange, past the hand; x (the approach) along the
    # flange's x. The bit is not collision geometry.
    link: arm_tool_link
    pose: {xyz: [0.3, 0, 0]}
objects:
  panel:
    movable: false  # on its fixture: the drill touches it, never carries it
    shape: {type: box, size: [0.02, 3.0, 0.5]}
    mass: 8.0
    color: [0.75, 0.78, 0.8, 1]
    handles:
      # each hole's frame at the bottom of the hole, x into the panel; 5 cm stand-off
      left_1: {pose: {xyz: [0.0, 1.3, 0.08]}, clearance: 0.05, symmetry: {free_rotation: x}}
      left_2: {pose: {xyz: [0.0, 1.1, 0.08]}, clearance: 0.05, symmetry: {free_rotation: x}}
      left_3: {pose: {xyz: [0.0, 1.2, -0.08]}, clearance: 0.05, symmetry: {free_rotation: x}}
      right_1: {pose: {xyz: [0.0, -1.1, 0.08]}, clearance: 0.05, symmetry: {free_rotation: x}}
      right_2: {pose: {xyz: [0.0, -1.3, 0.08]}, clearance: 0.05, symmetry: {free_rotation: x}}
      right_3: {pose: {xyz: [0.0, -1.2, -0.08]}, clearance: 0.05, symmetry: {free_rotation: x}}
    markers:
      centre: {dictionary: DICT_4X4_50, id: 3, size: 0.1, pose: {xyz: [-0.0101, 0, -0.1], quat: [0.5, -0.5, -0.5, 0.5]}}
      left: {dictionary: DICT_4X4_50, id: 4, size: 0.08, pose: {xyz: [-0.0101, 1.0, -0.18], quat: [0.5, -0.5, -0.5, 0.5]}}
      right: {dictionary: DICT_4X4_50, id: 5, size: 0.08, pose: {xyz: [-0.0101, -1.0, -0.18], quat: [0.5, -0.5, -0.5, 0.5]}}
environment:
  stand:  # the fixture's post under the panel
    shape: {type: box, size: [0.08, 0.08, 0.62]}
    pose: {xyz: [1.0, 0, 0.31]}
    color: [0.3, 0.3, 0.35, 1]
cameras:
  scene:  # behind the robot, 2 m up, looking at the panel's centre
    pose: {xyz: [-0.5, 0, 2.0], quat: [0.63125579, -0.63125579, 0.31861595, -0.31861595]}
    resolution: [1280, 960]
    fovy: 1.0
  left:  # behind the robot, facing the left group of holes
    pose: {xyz: [-0.30, 0.84, 1.80], quat: [0.70293736, -0.53362801, 0.28432668, -0.37453778]}
    resolution: [1280, 960]
    fovy: 0.8
  right:  # behind the robot, facing the right group of holes
    pose: {xyz: [-0.30, -0.84, 1.80], quat: [-0.53362801, 0.70293736, -0.37453778, 0.28432668]}
    resolution: [1280, 960]
    fovy: 0.8
planner: {max_acceleration: 0.5}  # the base and the light arm track gentle moves within a millimetre
workspace: {lower: [-1.0, -2.0, 0.0], upper: [2.0, 2.0, 2.0]}
init:
  roots: {tiago: {xyz: [0, 0, 0]}}
  robots: {tiago: {torso_lift_joint: 0.2, arm_1_joint: 0.24, arm_2_joint: -1.28, arm_3_joint: -0.61, arm_4_joint: 1.89, arm_5_joint: -1.43, arm_6_joint: 1.41, arm_7_joint: 0.32}}
  objects: {panel: {xyz: [1.0, 0, 0.9]}}
goal:
  visit: [{gripper: tiago/drill, handles: "panel/.*"}]
  order: shortest
  return_home: true
  dwell_s: 1.0
