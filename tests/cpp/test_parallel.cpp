// detail::parallel_for, the library's one parallel loop (cpp/src/core/detail/parallel.hpp).
#include "../../cpp/src/core/detail/parallel.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

using graspxfer::detail::parallel_for;

TEST(ParallelFor, RunsEveryIterationOnce) {
  for (int threads : {1, 2, 4}) {
    std::vector<int> hits(1000, 0);
    parallel_for(1000, threads, [&](std::ptrdiff_t i) { hits[static_cast<std::size_t>(i)] += 1; }, 8, 16);
    for (int h : hits) ASSERT_EQ(h, 1);
  }
  int calls = 0;
  parallel_for(0, 4, [&](std::ptrdiff_t) { ++calls; });
  parallel_for(-3, 4, [&](std::ptrdiff_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(ParallelFor, AnExceptionInAnIterationReachesTheCallerAsTheSerialLoopWouldThrowIt) {
  // Thrown inside the parallel region by two iterations: the process is not terminated, every
  // other iteration still runs, and the caller gets the exception of the lowest index.
  for (int threads : {1, 2, 4}) {
    std::atomic<int> done{0};
    try {
      parallel_for(64, threads, [&](std::ptrdiff_t i) {
        if (i == 41 || i == 7) throw std::runtime_error("iteration " + std::to_string(i));
        ++done;
      });
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "iteration 7");
    }
    EXPECT_EQ(done.load(), 62);
  }
}

TEST(ParallelFor, UsesTheThreadsItIsGivenOnlyAboveMinN) {
  if (omp_get_num_procs() < 2) GTEST_SKIP() << "one processor";
  std::atomic<int> most{0};
  parallel_for(64, 2, [&](std::ptrdiff_t) {
    int t = omp_get_num_threads(), m = most.load();
    while (t > m && !most.compare_exchange_weak(m, t)) {
    }
  });
  EXPECT_EQ(most.load(), 2);
  most = 0;
  parallel_for(16, 2, [&](std::ptrdiff_t) { most = std::max(most.load(), omp_get_num_threads()); }, 8, 16);
  EXPECT_EQ(most.load(), 1);  // n <= min_n: serial
}
