#include "mskstab/sweep/sweep.hpp"

#include <atomic>
#include <cmath>

#include "helpers.hpp"

namespace mskstab::sweep {
namespace {

TEST(Sweep, ResultsDoNotDependOnTheNumberOfThreads) {
  auto f = [](std::size_t i, unsigned) { return std::sin(0.001 * static_cast<double>(i)) * std::exp(-1e-5 * i); };
  const auto one = map<double>(10007, f, {.threads = 1});
  const auto many = map<double>(10007, f, {.threads = 7});
  EXPECT_EQ(one, many);
}

TEST(Sweep, SharesPartitionTheRange) {
  for (std::size_t n : {0u, 1u, 10u, 1001u}) {
    std::size_t covered = 0, expect_begin = 0;
    for (std::size_t r = 0; r < 3; ++r) {
      const Share s = share(n, r, 3);
      EXPECT_EQ(s.begin, expect_begin);
      covered += s.end - s.begin;
      expect_begin = s.end;
    }
    EXPECT_EQ(covered, n);
  }
  std::atomic<int> calls{0};
  for_each(100,
           [&](std::size_t i, unsigned) {
             EXPECT_GE(i, 50u);
             ++calls;
           },
           {.rank = 1, .ranks = 2});
  EXPECT_EQ(calls.load(), 50);
}

TEST(Sweep, ExceptionsReachTheCaller) {
  EXPECT_THROW(for_each(1000,
                        [](std::size_t i, unsigned) {
                          if (i == 500) throw std::runtime_error("x");
                        },
                        {.threads = 2}),
               std::runtime_error);
  test::ExpectInputError([] { for_each(10, [](std::size_t, unsigned) {}, {.rank = 2, .ranks = 2}); }, {"rank"});
}

}  // namespace
}  // namespace mskstab::sweep
