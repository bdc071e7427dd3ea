#pragma once
// The bundled grasp scenes as they were before the default became the candidates grasp (issue #25): the can
// 4.5 cm across (wider than NAO's open hand fits round), nearer the body at (0.17, -0.10), where the paper's
// centre grasp (approach from above, the hand point at the object's centre) reaches it, and the obstacle
// block 10 cm tall across the straight hand path from the start to above the can. The tests that pin the
// centre mode's guarantees (kept as `--grasp centre` for the paper's comparison) render them from the shipped
// scene files with those two lines put back, with the shipped scenes' seeds (11, 12).

#include <map>
#include <string>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/perception/simulate.hpp"
#include "test_support.hpp"

namespace naograsp::test {

inline void replaceOnce(std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw ConfigError("paper_scenes.hpp: '" + from + "' not in the scene file");
  text.replace(at, from.size(), to);
}

/// "grasp_clear" or "grasp_obstacle" with the can at (0.17, -0.10, 0.025) (and the block 10 cm tall),
/// rendered once per process.
inline const perception::Cloud& paperGraspScene(const std::string& scene) {
  static std::map<std::string, perception::Cloud> cache;
  auto it = cache.find(scene);
  if (it != cache.end()) return it->second;
  std::string text = readFile(sourceDir() + "/clouds/" + scene + ".yaml");
  replaceOnce(text, "center_m: [0.23, -0.12, 0.025], radius_m: 0.0175", "center_m: [0.17, -0.10, 0.025], radius_m: 0.0225");
  if (scene == "grasp_obstacle")
    replaceOnce(text, "center_m: [0.19, -0.08, -0.0075], size_m: [0.04, 0.03, 0.025]",
                "center_m: [0.155, -0.16, 0.03], size_m: [0.04, 0.03, 0.10]");
  const std::string dir = makeTempDir("paper_scene");
  writeFileAtomic(dir + "/scene.yaml", text);
  Rng rng(scene == "grasp_obstacle" ? 12 : 11);
  auto capture = perception::renderScene(perception::loadScene(dir + "/scene.yaml"), rng);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return cache.emplace(scene, std::move(capture.cloud)).first->second;
}

/// The true centre of the paper scenes' can (torso frame).
inline Vec3 paperCanCenter() { return Vec3(0.17, -0.10, 0.025); }

}  // namespace naograsp::test
