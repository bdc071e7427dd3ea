#pragma once
/// \file Numbers in machine-read text files (ROS YAML documents): exact, and short.

#include <string>

namespace naograsp {

/// The shortest decimal text that reads back to the same double, always with a '.' or an exponent so YAML
/// reads a float ("0.0", "1.0", "0.1", "1e-09"); "nan", "inf", "-inf" for the non-finite values.
std::string shortestNumber(double v);

}  // namespace naograsp
