#include <gtest/gtest.h>

#include "clearcert/conformal.hpp"
#include "clearcert/geometry.hpp"

namespace clearcert {
namespace {

TEST(Smoke, AxisAlignedGap) {
  const Box box{4.0, 2.0};
  EXPECT_DOUBLE_EQ(signed_distance({0, 0, 0}, box, {10, 0, 0}, box), 6.0);
  EXPECT_DOUBLE_EQ(sat_margin({0, 0, 0}, box, {10, 0, 0}, box), 6.0);
  EXPECT_EQ(conformal_rank(9, 0.1), 9u);
}

}  // namespace
}  // namespace clearcert
