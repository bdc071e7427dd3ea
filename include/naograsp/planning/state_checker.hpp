#pragma once
/// \file The validity interface planning sees: naograsp::StateChecker from core (so that the mapping module,
/// which implements it, does not depend on planning). Planning never includes PCL, OctoMap or FCL.

#include "naograsp/core/state_checker.hpp"

namespace naograsp::planning {

using StateChecker = naograsp::StateChecker;

}  // namespace naograsp::planning
