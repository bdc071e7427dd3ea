// Target selection among the candidate clusters, and the rule that decided in words (select.hpp).
#include "naograsp/perception/select.hpp"

#include <cstdio>
#include <limits>

namespace naograsp::perception {

Result<int> selectTarget(const Cloud& cloud, const std::vector<std::vector<int>>& clusters, const TargetParams& p) {
  std::vector<int> ok;
  for (std::size_t k = 0; k < clusters.size(); ++k)
    if (int(clusters[k].size()) >= p.min_points) ok.push_back(int(k));
  if (ok.empty())
    return Result<int>::failure(Status::kNotFound, "no target: no candidate cluster has >= " +
                                                       std::to_string(p.min_points) + " points");
  if (p.use_hint) {
    const Vec3 hint(p.hint_m[0], p.hint_m[1], p.hint_m[2]);
    int best = ok[0];
    double best_d = std::numeric_limits<double>::infinity();
    for (int k : ok) {
      Vec3 c = Vec3::Zero();
      for (int i : clusters[std::size_t(k)]) c += cloud.xyz[i].vec();
      c /= double(clusters[std::size_t(k)].size());
      const double d = (c - hint).norm();
      if (d < best_d) best_d = d, best = k;
    }
    return best;
  }
  // `clusters` is sorted largest first.
  if (ok.size() > 1 && double(clusters[std::size_t(ok[1])].size()) >= p.ambiguity_ratio * double(clusters[std::size_t(ok[0])].size()))
    return Result<int>::failure(Status::kInvalidInput,
                                "several equal candidates (" + std::to_string(clusters[std::size_t(ok[0])].size()) +
                                    " and " + std::to_string(clusters[std::size_t(ok[1])].size()) +
                                    " points); give a hint (target.hint_m) or a narrower colour range");
  return ok[0];
}


std::string describeSelection(const Cloud& cloud, const std::vector<std::vector<int>>& c, int pick, const TargetParams& p) {
  std::size_t n_ok = 0;
  for (const auto& k : c) n_ok += int(k.size()) >= p.min_points ? 1 : 0;
  const std::size_t mine = c[std::size_t(pick)].size();
  char buf[256];
  if (p.use_hint) {
    Vec3 m = Vec3::Zero();
    for (int i : c[std::size_t(pick)]) m += cloud.xyz[std::size_t(i)].vec();
    m /= double(mine);
    const double d = (m - Vec3(p.hint_m[0], p.hint_m[1], p.hint_m[2])).norm();
    std::snprintf(buf, sizeof buf, "hint: nearest of %zu candidates to the hint (%.0f mm away, %zu colour points)", n_ok,
                  1000 * d, mine);
  } else if (n_ok <= 1) {
    std::snprintf(buf, sizeof buf, "only candidate of the colour (%zu points)", mine);
  } else {
    std::size_t next = 0;
    for (std::size_t k = 0; k < c.size(); ++k)
      if (int(k) != pick && int(c[k].size()) >= p.min_points) next = std::max(next, c[k].size());
    std::snprintf(buf, sizeof buf, "largest of %zu candidates of the colour (%zu points; next %zu = %.0f %%, ambiguous "
                  "from %.0f %%)", n_ok, mine, next, 100.0 * double(next) / double(mine), 100.0 * p.ambiguity_ratio);
  }
  return buf;
}

}  // namespace naograsp::perception
