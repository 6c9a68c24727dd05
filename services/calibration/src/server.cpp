#include "clearcert/calibration/server.hpp"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <fstream>
#include <mutex>
#include <sstream>

#include "auth.hpp"
#include "clearcert/calibration/open_store.hpp"
#include "clearcert/error.hpp"
#include "health.hpp"
#include "metrics.hpp"
#include "monitor.hpp"
#include "periodic_task.hpp"
#include "retention.hpp"
#include "service.hpp"

namespace clearcert::calibration {
namespace {

std::string read_file(const std::filesystem::path& path, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  require(in.good(), field, "cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::shared_ptr<grpc::ServerCredentials> credentials(const ServerConfig& config) {
  if (config.insecure) {
    spdlog::warn("plaintext gRPC (insecure: true) — for local development only");
    return grpc::InsecureServerCredentials();
  }
  grpc::SslServerCredentialsOptions ssl;
  ssl.pem_key_cert_pairs.push_back(
      {read_file(config.tls_key, "tls.key"), read_file(config.tls_certificate, "tls.certificate")});
  return grpc::SslServerCredentials(ssl);
}

}  // namespace

struct CalibrationServer::Impl {
  CalibrationMetrics metrics;  // first in, last out: the service and health monitor feed it
  std::unique_ptr<ResidualStore> store;
  std::unique_ptr<CalibrationService> service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::once_flag shutdown_once;
  std::unique_ptr<HealthMonitor> health;
  std::unique_ptr<RetentionTask> retention;
  std::unique_ptr<CoverageMonitor> monitor;
  std::unique_ptr<PeriodicTask> monitor_task;
  std::unique_ptr<PeriodicTask> stats_task;
};

CalibrationServer::CalibrationServer(const ServerConfig& config) : impl_(std::make_unique<Impl>()) {
  StoreOptions store;
  store.password_file = config.database_password_file.string();
  store.connections = config.database_connections;
  store.wait_for_database = true;  // a replica starts NOT_SERVING and waits for its database
  impl_->store = open_store(config.database.string(), store);
  impl_->service = std::make_unique<CalibrationService>(
      *impl_->store, Authorizer(config.tokens), config.max_batch_records,
      static_cast<std::size_t>(config.ingest_workers), impl_->metrics, config.monitor);
  // Before gRPC listens: a bad metrics address fails the start with nothing served.
  if (!config.metrics_listen.empty()) impl_->metrics.serve(config.metrics_listen);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  // gRPC sets SO_REUSEPORT by default: a second server on a port already served would start
  // and the kernel would split connections between the two (and their databases).
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(config.listen, credentials(config), &impl_->port);
  builder.SetMaxReceiveMessageSize(static_cast<int>(config.max_message_bytes));
  builder.RegisterService(impl_->service.get());
  impl_->server = builder.BuildAndStart();
  if (!impl_->server || impl_->port == 0) {
    throw std::runtime_error("cannot listen on " + config.listen +
                             ": the address is in use (by another clearcert-calibration?) or "
                             "not available on this machine");
  }
  // Changes other replicas make wake this one's watch streams too.
  impl_->store->subscribe_changes([service = impl_->service.get()] { service->store_changed(); });
  impl_->health =
      std::make_unique<HealthMonitor>(*impl_->store, *impl_->server->GetHealthCheckService(),
                                      [m = &impl_->metrics](bool up, auto elapsed) {
                                        m->store_probed(up, elapsed);
                                      });
  if (config.retention_days > 0) {
    // Hourly: a day's sessions go at most an hour after their last day.
    impl_->retention = std::make_unique<RetentionTask>(*impl_->store, config.retention_days,
                                                       std::chrono::hours(1));
  }
  if (!config.monitor.aliases.empty()) {
    impl_->monitor = std::make_unique<CoverageMonitor>(
        *impl_->store, config.monitor, CoverageMonitor::Clock{},
        [m = &impl_->metrics](const std::string& fingerprint, const std::string& alias,
                              const MonitorView& view) {
          m->monitor_updated(report_of(fingerprint, alias, view));
        },
        [service = impl_->service.get()] { service->store_changed(); });
    impl_->monitor_task = std::make_unique<PeriodicTask>(
        "coverage monitor",
        std::chrono::milliseconds(
            static_cast<std::int64_t>(config.monitor.interval_seconds * 1000)),
        [m = impl_->monitor.get()] { m->run_pass(); });
  }
  // Versions per fingerprint and the database's size, for the metrics.
  impl_->stats_task = std::make_unique<PeriodicTask>(
      "store statistics", std::chrono::seconds(15),
      [store = impl_->store.get(), m = &impl_->metrics] { m->store_stats(store->stats()); });
  spdlog::info("calibration service listening on port {} ({}), database {}", impl_->port,
               config.insecure ? "plaintext" : "TLS", describe_database(config.database.string()));
}

CalibrationServer::~CalibrationServer() { shutdown(); }

int CalibrationServer::port() const { return impl_->port; }

int CalibrationServer::metrics_port() const { return impl_->metrics.port(); }

void CalibrationServer::shutdown() {
  std::call_once(impl_->shutdown_once, [this] {
    impl_->stats_task.reset();
    impl_->monitor_task.reset();
    impl_->retention.reset();
    impl_->health.reset();
    impl_->server->GetHealthCheckService()->Shutdown();
    impl_->service->stop_watches();
    impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
    impl_->server->Wait();
    impl_->service->drain();
    impl_->store.reset();
    spdlog::info("calibration service stopped");
  });
}

}  // namespace clearcert::calibration
