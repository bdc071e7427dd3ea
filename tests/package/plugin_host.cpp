// Loads the shared library plugin.cpp builds (linked to it) and checks its FK -> IK round trip.
#include <iostream>

extern "C" double naograsp_plugin_round_trip();

int main() {
  const double miss = naograsp_plugin_round_trip();
  std::cout << "shared library: FK -> IK round trip misses by " << miss << " m\n";
  return miss >= 0.0 && miss < 1e-9 ? 0 : 1;
}
