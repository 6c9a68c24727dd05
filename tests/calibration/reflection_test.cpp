// gRPC server reflection on the real clearcert-calibration binary, read by a client generated
// from the standard reflection definition (Debian's grpc-proto): generic tools such as grpcurl
// and grpc_cli can discover the services and decode the contract without our .proto files.
// The server runs in its own process because libgrpc++_reflection registers the same
// message types as the generated client, and one process cannot hold both.
#include <google/protobuf/descriptor.pb.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"

extern char** environ;

namespace clearcert::calibration::testing {
namespace {

// The real server on 127.0.0.1, an ephemeral port, plaintext, a database of its own.
class ServerProcess {
 public:
  ServerProcess() {
    dir_ = std::filesystem::temp_directory_path() /
           ("clearcert-reflection-test-" + std::to_string(getpid()) + "-" +
            std::to_string(std::random_device{}()));
    std::filesystem::create_directories(dir_);
    std::ofstream(dir_ / "calibration.yaml") << "listen: \"127.0.0.1:0\"\n"
                                             << "database: calibration.db\n"
                                             << "insecure: true\n";
    std::vector<std::string> args = {CLEARCERT_CALIBRATION_BINARY, "--config",
                                     (dir_ / "calibration.yaml").string(), "--port-file",
                                     (dir_ / "port").string()};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) {
      throw std::runtime_error("cannot spawn " + args[0]);
    }
  }
  ~ServerProcess() {
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  // Waits for the port file, written once the server listens.
  int port() const {
    for (int i = 0; i < 2000; ++i) {
      std::ifstream in(dir_ / "port");
      int port = 0;
      if (in >> port && port > 0) return port;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    throw std::runtime_error("server did not start");
  }

 private:
  std::filesystem::path dir_;
  pid_t pid_ = -1;
};

namespace reflection = grpc::reflection::v1alpha;

class ReflectionStream {
 public:
  explicit ReflectionStream(int port)
      : stub_(reflection::ServerReflection::NewStub(grpc::CreateChannel(
            "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()))) {
    context_.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    stream_ = stub_->ServerReflectionInfo(&context_);
  }

  reflection::ServerReflectionResponse ask(const reflection::ServerReflectionRequest& request) {
    reflection::ServerReflectionResponse response;
    EXPECT_TRUE(stream_->Write(request));
    EXPECT_TRUE(stream_->Read(&response));
    return response;
  }

  grpc::Status finish() {
    stream_->WritesDone();
    return stream_->Finish();
  }

 private:
  std::unique_ptr<reflection::ServerReflection::Stub> stub_;
  grpc::ClientContext context_;  // no token: reflection, like health, is open
  std::unique_ptr<grpc::ClientReaderWriter<reflection::ServerReflectionRequest,
                                           reflection::ServerReflectionResponse>>
      stream_;
};

TEST(CalibrationReflection, ListsTheServicesAndDescribesTheContract) {
  const ServerProcess server;
  ReflectionStream stream(server.port());

  reflection::ServerReflectionRequest list;
  list.set_list_services("");
  const auto services = stream.ask(list);
  ASSERT_TRUE(services.has_list_services_response()) << services.DebugString();
  std::vector<std::string> names;
  for (const auto& s : services.list_services_response().service()) names.push_back(s.name());
  for (const char* expected : {"clearcert.v1.Calibration", "grpc.health.v1.Health",
                               "grpc.reflection.v1alpha.ServerReflection"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }

  reflection::ServerReflectionRequest describe;
  describe.set_file_containing_symbol("clearcert.v1.Calibration");
  const auto files = stream.ask(describe);
  ASSERT_TRUE(files.has_file_descriptor_response()) << files.DebugString();
  ASSERT_GE(files.file_descriptor_response().file_descriptor_proto_size(), 1);
  google::protobuf::FileDescriptorProto file;
  ASSERT_TRUE(file.ParseFromString(files.file_descriptor_response().file_descriptor_proto(0)));
  EXPECT_EQ(file.name(), "clearcert/v1/calibration.proto");
  EXPECT_EQ(file.package(), "clearcert.v1");
  ASSERT_EQ(file.service_size(), 1);
  std::vector<std::string> methods;
  for (const auto& m : file.service(0).method()) methods.push_back(m.name());
  EXPECT_EQ(methods, (std::vector<std::string>{"SubmitResiduals", "FreezeVersion", "GetCalibration",
                                               "ListVersions", "SetAlias", "WatchCalibration",
                                               "EvaluateVersion", "GetMonitor", "WatchMonitor"}));

  reflection::ServerReflectionRequest unknown;
  unknown.set_file_containing_symbol("clearcert.v1.NoSuchService");
  const auto error = stream.ask(unknown);
  ASSERT_TRUE(error.has_error_response());
  EXPECT_EQ(error.error_response().error_code(), static_cast<int>(grpc::StatusCode::NOT_FOUND));

  EXPECT_TRUE(stream.finish().ok());
}

}  // namespace
}  // namespace clearcert::calibration::testing
