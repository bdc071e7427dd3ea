#pragma once
/// \file Forward kinematics of the NAO arm by the modified D-H method (paper eq. 2.1-2.3; the rows are the
/// verified chain of ../shared/nao/README.md, since the paper's Table 2.1 is garbled) and the analytic
/// Jacobian. All outputs in the torso frame, SI units.

#include "naograsp/kinematics/arm_model.hpp"

namespace naograsp::kinematics {

/// Fills every link frame (shoulder, elbow, wrist, hand) and D-H frame of `data` for joints `q`
/// (q.size() == model.dof(); limits are not checked). Does not touch data.jacobian.
void forwardKinematics(const ArmModel& model, const JointVector& q, ArmData& data);

/// Forward kinematics plus the 6xN geometric Jacobian of the hand point into data.jacobian
/// (rows: linear then angular velocity, torso frame).
void computeJacobian(const ArmModel& model, const JointVector& q, ArmData& data);

/// The Jacobian alone (convenience; allocates an ArmData on the stack).
ArmJacobian computeJacobian(const ArmModel& model, const JointVector& q);

/// Pose of the hand frame in the torso frame, T_torso_hand.
Pose handPose(const ArmModel& model, const JointVector& q);

/// Hand point in the torso frame (m).
Vec3 handPosition(const ArmModel& model, const JointVector& q);

}  // namespace naograsp::kinematics
