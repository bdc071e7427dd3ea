# The grasp run's shipped configuration, which is also what `naograsp grasp` uses without --config (a test
# keeps the built-in defaults equal to this file and collision.yaml). Torso frame, SI units.
arm: right
# Joints at capture time (ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll): hand out to the right,
# above the table, at about (0.138, -0.216, 0.037) m.
start_joints_deg: [20, -60, 0, 50]
target_hsv: "0:10,100:255,50:255"     # red (OpenCV H 0-179; wraps round for e.g. 170:10)
approach: {direction: [0, 0, 1], distance_m: 0.05}   # centre: p1 5 cm above p2; candidates: the distance along each approach
grasp_offset_m: [0, 0, 0]             # centre: p2 = estimated object centre + this
lift_height_m: 0.04                   # p3 = p2 + 4 cm up
place_m: [0.18, -0.04, 0.05]          # p4
place_on_table: true                  # p4's z puts the object's bottom place_clearance_m above the table (false: place_m's z)
place_clearance_m: 0.005
# How the grasp is chosen. candidates (the default): top and side grasps from the object's shape (box or cylinder) that NAO's hand can
# hold (nao_V50.urdf hand model) and the arm can approach (forearm and closing axis within the cone, the wrist
# yaw held at 0), planned in rank order; the target is an obstacle until the fingers close; payload torque
# checked against the URDF effort; out of reach: the base move that helps (ALMotion.moveTo). centre: the
# paper's (the hand point at the object's centre + grasp_offset_m, from `approach`), for the comparison.
grasp: {mode: candidates, payload_kg: 0.05, approach_cone_deg: 20, azimuths: 24, heights: 6, max_attempts: 6}
exclude_margin_m: 0.015               # the map config's exclude_margin_m (one setting), around target and arm
planner:
  name: irrtstar
  space: cartesian
  step_m: 0.02
  goal_radius_m: 0.002
  resolution_m: 0.004
  stop_at_first: true       # the first path, shortcut; false: improve it until the budget ends
  iterations: 3000
  time_s: 2.0               # a safety cap: the iteration budget decides, so a seed gives one trajectory
  seed: 1
trajectory:
  velocity_fraction: 0.5    # of the limits on the straight motion; the sent cubic peaks at 1.5 x (<= 2/3)
  keyframe_spacing_m: 0.01
  hand_close_s: 1.0
  hand_open_s: 1.0
check:
  resolution_rad: 0.01
  final_tolerance_m: 0.005
collision_config: collision.yaml
