#pragma once
/// \file The callbacks a long workflow takes instead of reading signals or printing: `cancel` is polled
/// between steps (true stops the workflow with Status::kCancelled, nothing partial returned) and `progress`
/// is told how far it is. Both may be empty.

#include <cstddef>
#include <functional>
#include <string>

namespace naograsp {

/// Returns true to stop.
using CancelFn = std::function<bool()>;
/// `done` of `total` steps finished; `item` names the one being worked on.
using ProgressFn = std::function<void(std::size_t done, std::size_t total, const std::string& item)>;

/// True when `cancel` is set and asks to stop.
inline bool cancelled(const CancelFn& cancel) { return cancel && cancel(); }

}  // namespace naograsp
