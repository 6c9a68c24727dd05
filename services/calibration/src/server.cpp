#include "clearcert/calibration/server.hpp"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <spdlog/spdlog.h>

#include <fstream>
#include <memory>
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

// gRPC finds a bad certificate or key only when it starts, and then fails as if the port
// were taken: check the pair here, naming the setting.
void check_key_pair(const std::string& certificate_pem, const std::string& key_pem,
                    const ServerConfig& config) {
  const auto bio = [](const std::string& pem) {
    return std::unique_ptr<BIO, decltype(&BIO_free)>(
        BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())), &BIO_free);
  };
  const auto cert_bio = bio(certificate_pem);
  const std::unique_ptr<X509, decltype(&X509_free)> certificate(
      PEM_read_bio_X509(cert_bio.get(), nullptr, nullptr, nullptr), &X509_free);
  const auto key_bio = bio(key_pem);
  const std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> key(
      PEM_read_bio_PrivateKey(key_bio.get(), nullptr, nullptr, nullptr), &EVP_PKEY_free);
  const bool pair = certificate && key && X509_check_private_key(certificate.get(), key.get()) == 1;
  ERR_clear_error();  // what failed is reported below; gRPC must not find it on this thread
  require(certificate != nullptr, "tls.certificate",
          "no PEM certificate in " + config.tls_certificate.string());
  require(key != nullptr, "tls.key",
          "no unencrypted PEM private key in " + config.tls_key.string());
  require(pair, "tls.key",
          config.tls_key.string() + " is not the key of " + config.tls_certificate.string());
}

std::shared_ptr<grpc::ServerCredentials> credentials(const ServerConfig& config) {
  if (config.insecure) {
    spdlog::warn("plaintext gRPC (insecure: true) — for local development only");
    return grpc::InsecureServerCredentials();
  }
  grpc::SslServerCredentialsOptions ssl;
  std::string key = read_file(config.tls_key, "tls.key");
  std::string certificate = read_file(config.tls_certificate, "tls.certificate");
  check_key_pair(certificate, key, config);
  ssl.pem_key_cert_pairs.push_back({std::move(key), std::move(certificate)});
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
  const std::shared_ptr<grpc::ServerCredentials> server_credentials = credentials(config);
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
  builder.AddListeningPort(config.listen, server_credentials, &impl_->port);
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
  const std::string where = config.listen.starts_with("unix:")
                                ? config.listen  // gRPC reports port 1 for a socket
                                : "port " + std::to_string(impl_->port);
  spdlog::info("calibration service listening on {} ({}), database {}", where,
               config.insecure ? "plaintext" : "TLS", describe_database(config.database.string()));
  if (config.tokens.empty()) spdlog::warn("no tokens configured: every call will be refused");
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
