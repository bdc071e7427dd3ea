#pragma once
/// \file Heap behaviour for programs that time contenders one after another.

namespace naograsp {

/// Tells glibc's malloc to keep freed memory instead of returning it to the system, so that whichever
/// contender runs after a big run does not pay page faults for fresh pages (it moved a 3-D first path from
/// 0.04 to 0.14 ms). A no-op elsewhere.
void keepFreedMemory();

}  // namespace naograsp
