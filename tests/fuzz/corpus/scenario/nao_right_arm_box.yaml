# NAO right arm in joint space (RShoulderPitch, RShoulderRoll, RElbowYaw, RElbowRoll; rad) around a box.
# The arm swings from hanging forward-down to raised forward-up; a box in front of the shoulder blocks the
# straight joint-space path (the hand passes through it near pitch 0), so the planner has to take the arm
# out sideways (shoulder roll) and round the box. Obstacles and the torso are boxes in the torso frame (m);
# the arm's upper arm, forearm and hand are capsules of link_radius_m on the FK link frames.
name: nao_right_arm_box
robot: nao_right_arm
dim: 4
bounds: [[-2.085, 2.085], [-1.326, 0.314], [-2.085, 2.085], [0.035, 1.544]]   # joint limits, rounded inwards
start: [1.3, -0.25, 0.0, 0.2]
goal: [-0.7, -0.25, 0.0, 0.2]
goal_radius: 0.05
step: 0.15
neighbor_radius: 0.4
check_resolution: 0.02     # rad, largest joint change between discrete checks along an edge
iterations: 3000
link_radius_m: 0.025
torso:
  min: [-0.06, -0.07, -0.12]
  max: [0.06, 0.07, 0.13]
obstacles:
  - box: {min: [0.15, -0.18, 0.04], max: [0.30, -0.04, 0.12]}
