# hpp_benchmark "ur3-spheres": a UR3 with its gripper swaps two 2 cm spheres lying on the
# ground (same models, bounds and poses as HPP's benchmark script, so the two compare).
name: ur3_spheres
robots:
  ur3:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'ur3/gripper'
    joint_limits:
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
# HPP places a sphere with a hand-written constraint: z = 0.02, roll = pitch = 0 (x, y, yaw
# free). Here a placement is an object polygon lying on an environment polygon, which fixes
# the same three coordinates: the sphere's polygon sits 0.02 below its centre and faces
# down, the ground's lies at z = 0 and faces up, so "polygon on polygon" means z = 0.02 and
# the sphere frame upright. HPP does not bound x and y, so the ground's polygon covers the
# whole workspace (wider than the 2 m x 1 m slab).
objects:
  sphere0: &sphere
    urdf: package://hpp_environments/urdf/construction_set/sphere.urdf
    srdf: package://hpp_environments/srdf/construction_set/sphere.srdf
    mass: 0.6
    handles:
      # the SRDF's 'handle' (x axis down: grasp from above); 'magnet' is not used. A sphere
      # looks the same turned about the approach axis, so that rotation is free (HPP's mask).
      handle: {symmetry: {free_rotation: x}}
    contact_surfaces:
      bottom: {polygon: [[-0.005, -0.005, -0.02], [-0.005, 0.005, -0.02], [0.005, 0.005, -0.02], [0.005, -0.005, -0.02]], support: false}  # nothing is stacked on a sphere
  sphere1: *sphere
environment:
  ground:  # a 2 m x 1 m slab; the top of its collision box is 1 cm below z = 0
    urdf: package://hpp_environments/urdf/construction_set/ground.urdf
    contact_surfaces:
      top: {polygon: [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]}
workspace: {lower: [-1, -1, -0.1], upper: [1, 1, 1]}  # HPP's bounds of the spheres' root joints
init:
  robots: {ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]}
  objects:
    sphere0: {xyz: [0.2, 0, 0.02]}
    sphere1: {xyz: [0.3, 0, 0.02]}
goal:  # swapped; the arm returns to its initial posture
  robots: {ur3: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0]}
  objects:
    sphere0: {xyz: [0.3, 0, 0.02]}
    sphere1: {xyz: [0.2, 0, 0.02]}
