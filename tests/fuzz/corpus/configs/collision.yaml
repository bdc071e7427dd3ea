# Arm collision model of the grasp run (mapping::ArmCollisionConfig keys). Near the target the hand must
# come within a few centimetres of the table, so the fingers' extension beyond the hand point and the
# safety margin are smaller than the mapping defaults.
hand_extension_m: 0.01
safety_margin_m: 0.005
motion_resolution_rad: 0.01
