# Panda with its two-finger hand moves a 5 cm cube carrying an ArUco marker across a
# table, watched by a fixed camera and a wrist camera: the showcase for execution and
# visual servoing.
name: panda_box
robots:
  panda:  # base at the world origin; the table starts 20 cm in front of it
    urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf
grippers:
  panda/hand:
    link: panda_hand
    # at the fingertip centre (the URDF's panda_hand_tcp), x along the hand's z: the
    # approach direction, as HPP's grippers; y is the fingers' closing direction
    pose: {xyz: [0, 0, 0.1034], rpy: [0, -1.5707963267948966, 0]}
    clearance: 0.02
    # the finger joints are held open while planning; 'closed' squeezes the 5 cm cube by
    # 1 mm per finger so that a position-controlled hand holds it by friction
    hold: {joints: [panda_finger_joint1, panda_finger_joint2], open: [0.04, 0.04], closed: [0.024, 0.024]}
objects:
  box:
    shape: {type: box, size: [0.05, 0.05, 0.05]}  # the open fingers are 8 cm apart
    mass: 0.1
    color: [0.9, 0.5, 0.1, 1]
    handles:
      # x axis down: grasp from above, the fingers closing on the box's +-y faces. No
      # symmetry: a cube turned about the approach axis is graspable only every 90 deg.
      top: {pose: {xyz: [0, 0, 0], quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}, clearance: 0.05}
    contact_surfaces:
      bottom: {polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]}
    markers:
      top: {dictionary: DICT_4X4_50, id: 7, size: 0.04, pose: {xyz: [0, 0, 0.025]}}  # 6.7 mm white border (one cell)
environment:
  table:
    shape: {type: box, size: [0.6, 1.0, 0.04]}
    # x from 0.2 to 0.8; the solid top is 1 mm below the contact polygon (z = 0), so that
    # a box placed on the polygon does not touch it (touching counts as a collision)
    pose: {xyz: [0.5, 0, -0.021]}
    color: [0.55, 0.4, 0.3, 1]
    contact_surfaces:  # 2 cm in from the edges
      top: {polygon: [[-0.28, -0.48, 0.021], [0.28, -0.48, 0.021], [0.28, 0.48, 0.021], [-0.28, 0.48, 0.021]]}
cameras:
  scene:  # looks at the table centre (0.5, 0, 0) from 0.67 m, 42 deg below the horizontal
    pose: {xyz: [1.0, 0, 0.45], rpy: [-2.3036114285814033, 0, 1.5707963267948966]}
    resolution: [640, 480]
    fovy: 0.8
  wrist:  # beside the hand, tilted 0.5 rad towards the fingers to see the box when near
    parent: panda/panda_hand
    pose: {xyz: [0.06, 0, 0.04], rpy: [0, -0.5, 0]}
    resolution: [640, 480]
    fovy: 1.0
workspace: {lower: [0, -0.6, -0.1], upper: [1, 0.6, 0.8]}
planner:
  # approach only from where the wrist camera sees the whole marker, so that the grasp can
  # be servoed on it (the fixed camera sees it from 0.7 m, about 25 px wide; once grasped
  # the hand hides it from both cameras, hence no preplace requirement)
  visibility: [{camera: wrist, marker: box/top, max_angle: 1.0, margin: 5, waypoints: [pregrasp]}]
init:
  robots: {panda: default}  # the SRDF's group state: fingertips 0.31 m ahead, 0.49 m up, pointing down
  objects: {box: {xyz: [0.5, -0.2, 0.025]}}
goal:
  robots: {panda: default}
  objects: {box: {xyz: [0.45, 0.25, 0.025], rpy: [0, 0, 0.5]}}
