# hpp_benchmark's romeo-placard: Romeo (free-flyer root) stands with both feet fixed and its
# centre of mass kept above them (HPP's static stability: pose of each foot + relative
# CoM, taken at init) and holds a 1.4 m placard, which it must turn by pi about the
# vertical: it regrasps it with the other hand in between. Robot, placard, bounds,
# grasp rules, hands locked open, init and goal (HPP's, projected on its constraints)
# are the benchmark's; HPP has no floor, the feet's contact surface here is where its
# soles are.
name: romeo_placard
robots:
  romeo:
    urdf: package://example-robot-data/robots/romeo_description/urdf/romeo.urdf
    srdf: package://example-robot-data/robots/romeo_description/srdf/romeo_moveit.srdf  # grippers romeo/l_hand, romeo/r_hand
    root_joint: freeflyer
    root_bounds: {x: [-1, 1], y: [-1, 1], z: [0, 2]}
    balance: {feet: [l_sole, r_sole], mode: fixed_feet, com: relative}
    locked_joints:  # both hands open, as the benchmark
      LHand: 1.0
      LFinger12: 1.06
      LFinger13: 1.06
      LFinger21: 1.06
      LFinger22: 1.06
      LFinger23: 1.06
      LFinger31: 1.06
      LFinger32: 1.06
      LFinger33: 1.06
      LThumb1: 0.0
      LThumb2: 1.06
      LThumb3: 1.06
      RHand: 1.0
      RFinger12: 1.06
      RFinger13: 1.06
      RFinger21: 1.06
      RFinger22: 1.06
      RFinger23: 1.06
      RFinger31: 1.06
      RFinger32: 1.06
      RFinger33: 1.06
      RThumb1: 0.0
      RThumb2: 1.06
      RThumb3: 1.06
objects:
  placard:  # handles placard/low and placard/high from its SRDF; no contact surface: always held
    urdf: package://hpp_environments/urdf/placard.urdf
    srdf: package://hpp_environments/srdf/placard.srdf
    mass: 0.1  # a foam-board placard (62 x 30 x 1 cm); its URDF says 5 kg, and Romeo's wrist yaw (0.86 N m) holds at most 0.25 kg where the plan turns it
environment:
  floor:  # its contact surface at the soles' height in HPP's configurations
    shape: {type: box, size: [2, 2, 0.02]}
    pose: {xyz: [0, 0, -0.0124]}  # its top 1 mm below the surface
    color: [0.7, 0.7, 0.7, 1]
    contact_surfaces:
      top: {polygon: [[-1, -1, 0.011], [1, -1, 0.011], [1, 1, 0.011], [-1, 1, 0.011]]}
workspace: {lower: [-1, -1, 0], upper: [1, 1, 1.5]}  # the placard's bounds
rules:  # the benchmark's grasps: (l_hand, low), (r_hand, high), both
  - {gripper: romeo/l_hand, handle: placard/high, allow: false}
  - {gripper: romeo/r_hand, handle: placard/low, allow: false}
planner:
  error_threshold: 0.0002
  max_projection_iterations: 40
  security_margin: 0.0  # the benchmark keeps none
init:
  roots: {romeo: {xyz: [0.013237055407, 0.008584081693, 0.838334903757], quat: [-0.077350527304, 0.082511134317, -0.090840005275, 0.989422509387]}}
  robots:
    romeo: {LHipYaw: 0.202696156939, LHipRoll: 0.176716363702, LHipPitch: -0.593744098695, LKneePitch: 0.808607160486,
            LAnklePitch: -0.395987521206, LAnkleRoll: -0.038831945546, RHipYaw: 0.200627256729, RHipRoll: 0.165573046247,
            RHipPitch: -0.4755628869, RKneePitch: 0.448653321758, RAnklePitch: -0.153862533287, RAnkleRoll: -0.027503678766,
            TrunkYaw: -0.382110221911, LShoulderPitch: -0.228290585346, LShoulderYaw: 1.021421592183, LElbowRoll: 0.574892611346,
            LElbowYaw: -1.335422989604, LWristRoll: -1.301005076674, LWristYaw: -0.407680724657, LWristPitch: 0.115425926933,
            NeckYaw: 0.359366870355, NeckPitch: -0.325953020562, HeadPitch: -0.331152912902, HeadRoll: 0.203876720481,
            RShoulderPitch: 0.900762691316, RShoulderYaw: -0.390386457673, RElbowRoll: 0.31725226129, RElbowYaw: 1.54752538311,
            RWristRoll: -0.010457205878, RWristYaw: 0.326818563741, RWristPitch: 0.244769599449}
  objects: {placard: {xyz: [0.433143526775, 0.022680006374, 1.194322458583], quat: [0.008650502298, -0.010097618491, 0.999911599499, 9.90341e-06]}}
goal:
  roots: {romeo: {xyz: [0.013237156686, 0.008584075525, 0.838334896443], quat: [-0.077350519635, 0.08251154596, -0.090842274449, 0.98942226732]}}
  robots:
    romeo: {LHipYaw: 0.202700822717, LHipRoll: 0.176715823462, LHipPitch: -0.593744823579, LKneePitch: 0.808607394333,
            LAnklePitch: -0.395988173566, LAnkleRoll: -0.038831919561, RHipYaw: 0.200631860798, RHipRoll: 0.165572244008,
            RHipPitch: -0.475564247311, RKneePitch: 0.448651889559, RAnklePitch: -0.153860874932, RAnkleRoll: -0.027503384074,
            TrunkYaw: -0.38212508104, LShoulderPitch: -0.228284230773, LShoulderYaw: 1.021409124328, LElbowRoll: 0.574897914028,
            LElbowYaw: -1.335439454375, LWristRoll: -1.301001707154, LWristYaw: -0.407680914141, LWristPitch: 0.115445387866,
            NeckYaw: 0.359366870355, NeckPitch: -0.325953020562, HeadPitch: -0.331152912902, HeadRoll: 0.203876720481,
            RShoulderPitch: 0.900762691316, RShoulderYaw: -0.390386457673, RElbowRoll: 0.31725226129, RElbowYaw: 1.54752538311,
            RWristRoll: -0.010457205878, RWristYaw: 0.326818563741, RWristPitch: 0.244769599449}
  objects: {placard: {xyz: [0.433134892511, 0.022666790423, 1.194323256097], quat: [0.010097664424, 0.008649216429, 3.84679e-07, 0.999911610208]}}
