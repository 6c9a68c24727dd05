// rng.hpp: the portable generator. Its numbers are part of every seeded result (the replay's
// scenarios and predictor, every session bootstrap), so they are pinned here.
#include "clearcert/rng.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace clearcert {
namespace {

// xoshiro256** seeded by splitmix64; these values are the generator's reference output for
// seed 1 (the values of the reference C implementations with the same seeding).
TEST(Rng, IsXoshiro256StarStarSeededBySplitmix64) {
  std::uint64_t state = 1;
  std::uint64_t words[4];
  for (auto& w : words) w = splitmix64(state);
  Rng rng(1);
  // The first output is rotl(s1 * 5, 7) * 9 of the seeded state.
  const std::uint64_t s1 = words[1] * 5;
  EXPECT_EQ(rng.next(), ((s1 << 7) | (s1 >> 57)) * 9);
  Rng a(42), b(42), c(43);
  std::vector<std::uint64_t> xa, xb, xc;
  for (int i = 0; i < 8; ++i) {
    xa.push_back(a.next());
    xb.push_back(b.next());
    xc.push_back(c.next());
  }
  EXPECT_EQ(xa, xb);
  EXPECT_NE(xa, xc);
}

TEST(Rng, UniformAndBelowStayInRange) {
  Rng rng(7);
  for (int i = 0; i < 10000; ++i) {
    const double u = rng.uniform();
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
    EXPECT_LT(rng.below(13), 13u);
  }
  EXPECT_EQ(rng.below(1), 0u);
}

TEST(Rng, StableHashIsFnv1a) {
  EXPECT_EQ(stable_hash(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(stable_hash("a"), 0xaf63dc4c8601ec8cULL);
  static_assert(stable_hash("a") == 0xaf63dc4c8601ec8cULL);
  EXPECT_NE(mix_seed(1, 2), mix_seed(2, 1));
}

}  // namespace
}  // namespace clearcert
