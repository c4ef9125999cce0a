#pragma once
// Private: the library's one parallel loop. body(i) for i in [0, n) on up to `threads` OpenMP
// threads (dynamic schedule, `chunk` iterations at a time; serial when threads <= 1 or n <= min_n).
// An exception thrown by an iteration never leaves the parallel region (that would terminate the
// process): each is kept, and the one of the lowest index is rethrown after the loop, so the
// caller sees what a serial loop would have thrown first.
#include <algorithm>
#include <cstddef>
#include <exception>
#include <vector>

namespace graspxfer {
namespace detail {

template <class Body>
void parallel_for(std::ptrdiff_t n, int threads, Body&& body, int chunk = 1, std::ptrdiff_t min_n = 1) {
  if (n <= 0) return;
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(n));
  const int t = std::max(1, threads);
  const int c = std::max(1, chunk);
#pragma omp parallel for schedule(dynamic, c) num_threads(t) if (t > 1 && n > min_n)
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    try {
      body(i);
    } catch (...) {
      errors[static_cast<std::size_t>(i)] = std::current_exception();
    }
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace detail
}  // namespace graspxfer
