# Two UR3 arms facing each other, 0.8 m apart, carry a 20 cm bar together over a low wall:
# the bar starts and ends held by both grippers, a closed kinematic chain (arm, bar, arm)
# whose straight move between the two postures runs the grippers into the wall; the chain
# must lift the bar over it (or one arm let go while the other carries the bar alone).
name: dual_arm_carry
robots:
  left:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'left/gripper'
    joint_limits: &ur3_limits  # HPP's UR3 bounds; the lift limits keep the upper arm above z = 0
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
  right:
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf  # gripper 'right/gripper'
    base: {xyz: [0.8, 0, 0], rpy: [0, 0, 3.141592653589793]}
    joint_limits: *ur3_limits
objects:
  bar:  # no contact surface: it can only be held, so the graph has grasp states only
    shape: {type: box, size: [0.2, 0.04, 0.04]}
    mass: 0.1
    handles:
      # one handle near each end, both grasped from above (x axis down), the fingers closing
      # on the bar's +-y faces; the left one is turned half a turn about its approach axis so
      # that both wrists stay inside their +-pi bounds from one side of the wall to the other
      left_end: {pose: {xyz: [-0.07, 0, 0], quat: [0.7071067811865476, 0, -0.7071067811865476, 0]}, clearance: 0.025}
      right_end: {pose: {xyz: [0.07, 0, 0], quat: [0, 0.7071067811865476, 0, 0.7071067811865476]}, clearance: 0.025}
environment:
  floor:  # top 2 mm below the bases, so that nothing passes under the wall
    shape: {type: box, size: [1.6, 1.2, 0.02]}
    pose: {xyz: [0.4, 0.0, -0.012]}
  wall:  # 12 cm high across the space between the arms; the bar is carried 6 cm above the floor
    shape: {type: box, size: [0.3, 0.04, 0.12]}
    pose: {xyz: [0.4, 0.0, 0.06]}
rules:  # first match decides: each gripper holds the end on its own side only
  - {gripper: left/gripper, handle: bar/left_end, allow: true}
  - {gripper: right/gripper, handle: bar/right_end, allow: true}
  - {allow: false}
workspace: {lower: [-0.4, -0.6, -0.1], upper: [1.2, 0.6, 0.8]}
# the right upper arm starts 7 mm from the wall: a margin below the default 1 cm
planner: {security_margin: 0.005}
# Both grippers on their handles (inverse kinematics to 1e-9), the bar 20 cm on either side
# of the wall; the goal gives the joints too, since a held bar goes where the arms take it.
init:
  robots:
    left: [0.249428960, -0.969332032, 1.786411930, -2.387876220, -1.570796326, 0.249428960]
    right: [-0.840298871, -0.969332032, 1.786411930, -2.387876220, -1.570796328, -0.840298871]
  objects: {bar: {xyz: [0.4, 0.2, 0.06]}}
goal:
  objects: {bar: {xyz: [0.4, -0.2, 0.06]}}
  robots:
    left: [-0.840298871, -0.969332032, 1.786411930, -2.387876220, -1.570796328, -0.840298871]
    right: [0.249428960, -0.969332032, 1.786411930, -2.387876220, -1.570796326, 0.249428960]
