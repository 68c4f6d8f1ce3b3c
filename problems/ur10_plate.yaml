# A UR10 with a drill drills 8 holes in a vertical plate held by a fixture. The plate is
# where the model says only to within centimetres: the ArUco marker printed between the
# holes lets the wrist and fixed cameras localize it before the holes are visited.
name: ur10_plate
robots:
  ur10:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur10_joint_limited_robot.urdf
    # the UR5's SRDF: the UR10 has the same links, and the same adjacent pairs never collide
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5.srdf
grippers:
  ur10/drill:
    link: tool0
    # the drill's tip, 15 cm out of the flange; x (the approach, the drilling direction)
    # along the flange's z. The bit itself is not modelled as collision geometry.
    pose: {xyz: [0, 0, 0.15], rpy: [0, -1.5707963267948966, 0]}
objects:
  plate:
    movable: false  # on its fixture: the drill touches it, never carries it
    shape: {type: box, size: [0.02, 0.6, 0.4]}  # 2 cm thick, its face towards the robot at -x
    mass: 5.0
    color: [0.75, 0.78, 0.8, 1]
    handles:
      # each hole's frame at the bottom of the hole (1 cm deep), x into the plate; the
      # drill does not care how it is turned about its axis; 5 cm stand-off
      hole_1: {pose: {xyz: [0.0, -0.21, 0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_2: {pose: {xyz: [0.0, -0.07, 0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_3: {pose: {xyz: [0.0, 0.07, 0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_4: {pose: {xyz: [0.0, 0.21, 0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_5: {pose: {xyz: [0.0, 0.21, -0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_6: {pose: {xyz: [0.0, 0.07, -0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_7: {pose: {xyz: [0.0, -0.07, -0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
      hole_8: {pose: {xyz: [0.0, -0.21, -0.1]}, clearance: 0.05, symmetry: {free_rotation: x}}
    markers:
      # on the face towards the robot, between the two rows of holes: z out of the face
      # (-x), x to the right seen from the robot (-y), y up
      front: {dictionary: DICT_4X4_50, id: 3, size: 0.08, pose: {xyz: [-0.0101, 0, 0], quat: [0.5, -0.5, -0.5, 0.5]}}
      # and one in each corner: 54 cm apart, their positions fix the plate's rotation
      corner_1: {dictionary: DICT_4X4_50, id: 4, size: 0.05, pose: {xyz: [-0.0101, 0.265, 0.165], quat: [0.5, -0.5, -0.5, 0.5]}}
      corner_2: {dictionary: DICT_4X4_50, id: 5, size: 0.05, pose: {xyz: [-0.0101, -0.265, 0.165], quat: [0.5, -0.5, -0.5, 0.5]}}
      corner_3: {dictionary: DICT_4X4_50, id: 6, size: 0.05, pose: {xyz: [-0.0101, -0.265, -0.165], quat: [0.5, -0.5, -0.5, 0.5]}}
      corner_4: {dictionary: DICT_4X4_50, id: 8, size: 0.05, pose: {xyz: [-0.0101, 0.265, -0.165], quat: [0.5, -0.5, -0.5, 0.5]}}
environment:
  stand:  # the fixture's post under the plate
    shape: {type: box, size: [0.08, 0.08, 0.38]}
    pose: {xyz: [0.95, 0, 0.19]}
    color: [0.3, 0.3, 0.35, 1]
  floor:
    shape: {type: box, size: [2.0, 2.0, 0.02]}
    pose: {xyz: [0.4, 0, -0.011]}
    color: [0.5, 0.5, 0.5, 1]
cameras:
  scene:  # behind the robot's left, 1.2 m from the plate, looking at its centre
    pose: {xyz: [0.1, -0.7, 1.2], quat: [0.78640393, -0.35684512, 0.20834889, -0.45915266]}
    resolution: [1280, 960]  # the markers in the corners are 25 px wide
    fovy: 0.8
  wrist:  # beside the drill on the flange, looking along it
    parent: ur10/tool0
    pose: {xyz: [0.0, 0.07, 0.02]}
    resolution: [640, 480]
    fovy: 1.0
workspace: {lower: [0.5, -0.6, 0.2], upper: [1.3, 0.6, 1.0]}
init:
  robots: {ur10: [0.0, -1.9, 1.9, 0.0, 1.5707963267948966, 0.0]}
  objects: {plate: {xyz: [0.95, 0, 0.6]}}
goal:
  visit: [{gripper: ur10/drill, handles: "plate/hole_.*"}]
  order: shortest
  return_home: true
  dwell_s: 1.0
