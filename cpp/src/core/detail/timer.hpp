#pragma once
// Private: wall-clock timing for the *_seconds fields of the results.

#include <chrono>

namespace graspxfer {
namespace detail {

using Clock = std::chrono::steady_clock;

// Seconds from t0 to now.
inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace detail
}  // namespace graspxfer
