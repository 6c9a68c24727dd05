// grpc.health.v1 on the real server, without a token.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "health_check.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

TEST(CalibrationHealth, ReportsServingWithoutAToken) {
  TestServer t;
  const HealthReply service = check_health(t.server->port(), "clearcert.v1.Calibration");
  EXPECT_EQ(service.code, grpc::StatusCode::OK);
  EXPECT_EQ(service.bytes, std::string("\x08\x01", 2));
  EXPECT_EQ(check_health(t.server->port(), "").bytes, std::string("\x08\x01", 2));
  EXPECT_EQ(check_health(t.server->port(), "no.such.Service").code, grpc::StatusCode::NOT_FOUND);
}

}  // namespace
}  // namespace clearcert::calibration::testing
