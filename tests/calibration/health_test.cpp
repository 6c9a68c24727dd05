// grpc.health.v1 on the real server, called by method name with a generic stub (the health
// messages are encoded by hand: HealthCheckRequest{service = 1}, HealthCheckResponse{status = 1},
// SERVING = 1), so the test needs no generated health code.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <future>

#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

std::string check_health(int port, const std::string& service, grpc::StatusCode* code) {
  auto channel =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  std::string request = {0x0a, static_cast<char>(service.size())};
  request += service;
  const grpc::Slice slice(request);
  const grpc::ByteBuffer in(&slice, 1);
  grpc::ByteBuffer out;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &in, &out,
                 [&](grpc::Status s) { done.set_value(s); });
  const grpc::Status status = done.get_future().get();
  *code = status.error_code();
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (status.ok() && out.Dump(&slices).ok()) {
    for (const grpc::Slice& s : slices)
      bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  return bytes;
}

TEST(CalibrationHealth, ReportsServingWithoutAToken) {
  TestServer t;
  grpc::StatusCode code;
  EXPECT_EQ(check_health(t.server->port(), "clearcert.v1.Calibration", &code),
            std::string("\x08\x01", 2));
  EXPECT_EQ(code, grpc::StatusCode::OK);
  EXPECT_EQ(check_health(t.server->port(), "", &code), std::string("\x08\x01", 2));
  check_health(t.server->port(), "no.such.Service", &code);
  EXPECT_EQ(code, grpc::StatusCode::NOT_FOUND);
}

}  // namespace
}  // namespace clearcert::calibration::testing
