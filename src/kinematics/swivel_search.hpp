#pragma once
// Private to the kinematics module: the position IK's search over the elbow swivel (see swivel_search.cpp).
#include <algorithm>
#include <limits>

#include "ik_common.hpp"

namespace naograsp::kinematics::ik {

struct SwivelProblem {
  Vec3 P;               // target - shoulder
  Vec3 c, u, v;         // elbow circle (relative to the shoulder): c + r (cos phi u + sin phi v)
  double r = 0.0;
  Vec3 ru, rv;          // r u, r v
  Vec3 J1;              // shoulder pitch column of the position Jacobian, y x P (the same at every swivel angle)
  Vec3 h;               // hand point in the elbow link frame before elbow roll (wrist yaw applied)
  double a = 0.0, inv_a = 0.0;  // |e|, 1 / |e|
  double psi = 0.0, cos_psi = 1.0, sin_psi = 0.0;  // e = a (cos psi, sin psi, 0)
  double rho_h = 0.0, inv_rho_h = 0.0, gamma = 0.0, cos_gamma = 1.0, sin_gamma = 0.0;  // (h.x, h.y) = rho_h (cos, sin) gamma
  double lo[4], hi[4], w[4], s[4];
};

// One branch at one swivel angle. Trivially constructible (arrays of them live on the stack per query).
struct SwivelPoint {
  double phi;
  bool exists;     // false past the stretched / folded elbow
  double q[4];
  double cost;     // weighted squared joint distance to the seed (4 joints); infinite if !exists
  double dcost;    // d cost / d phi
  double g;        // margin of the sampled limits (elbow yaw, elbow roll when active); -1 if !exists
  double dg;       // its derivative in phi (0: unknown)
  bool feasible() const { return exists && g >= -kLimitSlack; }
};

struct SwivelBest {
  bool near_stretched = false;  // the family comes near the stretched elbow (denser sampling)
  bool roll_binds = false;      // the elbow-roll limits cut some branch's range
  double cost = std::numeric_limits<double>::infinity();
  double q[4] = {0, 0, 0, 0};
  int evals = 0;
  double near_margin = -std::numeric_limits<double>::infinity();  // the least infeasible point offered
  double near_q[4] = {0, 0, 0, 0};
  void offer(const SwivelPoint& p) {
    if (p.exists && p.g > near_margin) {
      near_margin = p.g;
      std::copy(p.q, p.q + 4, near_q);
    }
    if (p.feasible() && p.cost < cost) {
      cost = p.cost;
      std::copy(p.q, p.q + 4, q);
    }
  }
};

/// The nearest in-limits member of the position-IK family of `pb` (weighted distance to its seed) in `best`;
/// false when no sample of any branch is within the limits.
bool solveSwivel(const SwivelProblem& pb, SwivelBest& best);

}  // namespace naograsp::kinematics::ik
