#include "mskstab/sweep/sweep.hpp"

#include <atomic>
#include <cmath>

#include "helpers.hpp"
#include "mskstab/sweep/internal/deal.hpp"

namespace mskstab::sweep {
namespace {

TEST(Sweep, ResultsDoNotDependOnTheNumberOfThreads) {
  auto f = [](std::size_t i, unsigned) { return std::sin(0.001 * static_cast<double>(i)) * std::exp(-1e-5 * i); };
  const auto one = map<double>(10007, f, {.threads = 1});
  const auto many = map<double>(10007, f, {.threads = 7});
  EXPECT_EQ(one, many);
}

// The deal gives every index to exactly one process, in chunks dealt round the processes.
TEST(Sweep, TheDealGivesEveryIndexToOneProcess) {
  struct Fake : Group {
    std::size_t r, p;
    Fake(std::size_t r, std::size_t p) : r(r), p(p) {}
    std::size_t rank() const override { return r; }
    std::size_t size() const override { return p; }
    std::vector<std::byte> all_gather(std::span<const std::byte> m) const override { return {m.begin(), m.end()}; }
  };
  for (std::size_t n : {0u, 1u, 10u, 1001u, 100000u})
    for (std::size_t p : {1u, 2u, 3u, 7u}) {
      std::vector<int> owner(n, -1);
      for (std::size_t r = 0; r < p; ++r) {
        const internal::Deal d = internal::deal(n, Fake(r, p));
        ASSERT_EQ(d.ranks, p);
        for (std::size_t k = 0; k < d.chunks_of(r); ++k) {
          const auto [b, e] = d.chunk_of(r, k);
          EXPECT_EQ(b, (r + k * p) * d.chunk);  // chunk c goes to process c mod p
          for (std::size_t i = b; i < e; ++i) {
            EXPECT_EQ(owner[i], -1);
            owner[i] = int(r);
          }
        }
      }
      for (std::size_t i = 0; i < n; ++i) ASSERT_NE(owner[i], -1) << n << " " << p;
      if (n >= 1000 && p > 1) {  // small chunks: balance
        EXPECT_GE(internal::deal(n, Fake(0, p)).chunks(), 32 * p);
      }
    }
}

// Alone (no MPI run), map gives every result in index order.
TEST(Sweep, AloneTheGroupIsThisProcess) {
  EXPECT_EQ(alone().size(), 1u);
  EXPECT_TRUE(RunContext{}.writes());
  EXPECT_EQ(&RunContext{}.processes(), &alone());
  const auto v = map<int>(1000, [](std::size_t i, unsigned) { return int(i * i % 97); }, {.threads = 3});
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], int(i * i % 97));
}

TEST(Sweep, ExceptionsReachTheCaller) {
  EXPECT_THROW(for_each(1000,
                        [](std::size_t i, unsigned) {
                          if (i == 500) throw std::runtime_error("x");
                        },
                        {.threads = 2}),
               std::runtime_error);
  test::ExpectInputError([] { for_each(10, [](std::size_t, unsigned) {}, {.threads = 5000}); }, {"--threads"});
}

}  // namespace
}  // namespace mskstab::sweep
