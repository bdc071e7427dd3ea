// Fuzzes every config loader with the same input: perception, occupancy map, arm collision, grasp run and
// simulator scene YAML (each rejects what it does not understand with ConfigError/IoError).
#include "fuzz_support.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/perception/simulate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace naograsp;
  const std::string path = fuzz::scratchFile(data, size, ".yaml");
  NAOGRASP_FUZZ_EXPECTED(perception::loadPerceptionConfig(path));
  NAOGRASP_FUZZ_EXPECTED(mapping::loadMapConfig(path));
  NAOGRASP_FUZZ_EXPECTED(mapping::loadArmCollisionConfig(path, kinematics::Side::kRight));
  NAOGRASP_FUZZ_EXPECTED(grasp::loadGraspConfig(path));
  NAOGRASP_FUZZ_EXPECTED(perception::loadScene(path));
  return 0;
}
