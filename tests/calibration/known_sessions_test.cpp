// The PostgreSQL store's hint of the sessions a replica found stored: keys, bounded
// generations, forgetting.
#include "postgres/known_sessions.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>

namespace clearcert::calibration::postgres {
namespace {

TEST(KnownSessions, KeysTellTheThreeNamesApartAndTheirOrder) {
  const std::uint64_t k = KnownSessions::key("fp", "nominal", "s1");
  EXPECT_EQ(k, KnownSessions::key("fp", "nominal", "s1"));
  EXPECT_NE(k, KnownSessions::key("fp", "nominal", "s2"));
  EXPECT_NE(k, KnownSessions::key("fp", "cvar0.30", "s1"));
  EXPECT_NE(k, KnownSessions::key("fp2", "nominal", "s1"));
  EXPECT_NE(KnownSessions::key("a", "b", "c"), KnownSessions::key("c", "b", "a"));
}

TEST(KnownSessions, KnowsWhatWasAddedUntilForgotten) {
  KnownSessions known;
  const std::array<std::uint64_t, 3> keys = {1, 2, 3};
  EXPECT_FALSE(known.contains(1));
  known.add(keys);
  for (const std::uint64_t k : keys) EXPECT_TRUE(known.contains(k));
  EXPECT_FALSE(known.contains(4));
  known.forget(std::array<std::uint64_t, 2>{1, 3});
  EXPECT_FALSE(known.contains(1));
  EXPECT_TRUE(known.contains(2));
  EXPECT_FALSE(known.contains(3));
}

TEST(KnownSessions, AFullGenerationMakesRoomAndKeepsTheKeysStillInUse) {
  KnownSessions known(2);
  known.add(std::array<std::uint64_t, 2>{1, 2});
  known.add(std::array<std::uint64_t, 1>{3});  // {1, 2} are the previous generation now
  EXPECT_TRUE(known.contains(1));              // back in the current one: {3, 1}
  known.add(std::array<std::uint64_t, 1>{4});  // {3, 1} previous, {4} current: 2 is gone
  EXPECT_FALSE(known.contains(2));
  EXPECT_TRUE(known.contains(1));
  EXPECT_TRUE(known.contains(3));
  EXPECT_TRUE(known.contains(4));
  // Re-adding a key the full current generation holds does not start a new one.
  KnownSessions full(2);
  full.add(std::array<std::uint64_t, 2>{7, 8});
  full.add(std::array<std::uint64_t, 1>{8});      // still {7, 8}
  full.add(std::array<std::uint64_t, 2>{9, 10});  // {7, 8} previous, {9, 10} current
  EXPECT_TRUE(full.contains(7));  // had 8 started one, {8, 9} would be previous, 7 gone
}

}  // namespace
}  // namespace clearcert::calibration::postgres
