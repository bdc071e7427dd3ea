#pragma once
/// \file Exceptions for bad external input, and the status/result type for expected failures.
/// Rule (STYLE.md): bad files, options or values throw ConfigError/IoError at load time with a message that
/// names the file, field, value and rule; expected failures (unreachable, not found, timeout) return Result.

#include "naograsp/core/enum_names.hpp"
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace naograsp {

/// A configuration, option or data value is wrong: message names the source, the field and the rule.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file cannot be read or written, or is not of the expected format.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Outcome of an algorithm that can fail in an expected way (after OMPL's PlannerStatus).
enum class Status {
  kOk,            ///< Success.
  kUnreachable,   ///< Target outside the reachable set or joint limits.
  kSingular,      ///< Target at a singularity where the requested quantity is undefined.
  kNotFound,      ///< Nothing matching (no plane, no target, no solution).
  kTimeout,       ///< Budget (iterations or time) exhausted before success.
  kInvalidInput,  ///< Input violates a precondition (degenerate data, start in collision, ...).
  kCancelled,     ///< Stopped on request (signal).
  kFailed,        ///< Any other failure; see the message.
};
inline constexpr EnumName<Status> kStatusNames[] = {{Status::kOk, "ok"}, {Status::kUnreachable, "unreachable"}, {Status::kSingular, "singular"}, {Status::kNotFound, "not_found"}, {Status::kTimeout, "timeout"}, {Status::kInvalidInput, "invalid_input"}, {Status::kCancelled, "cancelled"}, {Status::kFailed, "failed"}};
constexpr const auto& enumNames(Status) { return kStatusNames; }

/// Short lower-case name of a status ("ok", "unreachable", ...), used in JSON output.
const char* toString(Status s);

/// A value, or a status with a human-readable message. `ok()` iff a value is present. [[nodiscard]]: a
/// returned Result that is dropped is a failure nobody looked at (the compiler warns).
template <class T>
class [[nodiscard]] Result {
 public:
  /// Success.
  Result(T value) : value_(std::move(value)), status_(Status::kOk) {}  // NOLINT: implicit by design
  /// Failure with a status other than kOk.
  static Result failure(Status s, std::string message) {
    Result r;
    r.status_ = s;
    r.message_ = std::move(message);
    return r;
  }
  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  Status status() const { return status_; }
  const std::string& message() const { return message_; }
  const T& value() const& { return value_.value(); }
  T& value() & { return value_.value(); }
  T&& value() && { return std::move(value_).value(); }
  const T* operator->() const { return &value_.value(); }
  T* operator->() { return &value_.value(); }
  const T& operator*() const { return value_.value(); }

 private:
  Result() = default;
  std::optional<T> value_;
  Status status_ = Status::kFailed;
  std::string message_;
};

}  // namespace naograsp
