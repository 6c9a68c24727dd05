#include "harness.hpp"

#include <unistd.h>

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <random>

#include "clearcert/calibration/config.hpp"

namespace clearcert::evaluator::testing {
namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

TempDir::TempDir() {
  std::random_device rd;
  path = std::filesystem::temp_directory_path() /
         ("clearcert-evaluator-test-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path);
}
TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
}

int test_domain_id() { return 1 + static_cast<int>(getpid() % 200); }

DdsSettings test_dds_settings() {
  DdsSettings s;
  s.domain_id = test_domain_id();
  s.qos_file = std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/qos/clearcert.xml";
  return s;
}

EvaluatorConfig test_config(const std::filesystem::path& dir, int calibration_port) {
  EvaluatorConfig c;
  c.dds = test_dds_settings();
  c.spool.path = dir / "spool.sqlite";
  c.spool.retry_seconds = 0.2;
  c.calibration.enabled = calibration_port > 0;
  c.calibration.address = "127.0.0.1:" + std::to_string(calibration_port);
  c.calibration.insecure = true;
  c.calibration.token = kVehicleToken;
  c.calibration.reconnect_seconds = 0.2;
  c.log_level = "warn";
  return c;
}

Planner::Planner(const DdsSettings& settings, const std::string& name)
    : participant_(std::make_unique<DdsParticipant>(settings, name)) {
  participant_->register_clearcert_topics();
  query_writer_ = participant_->writer("query");
  outcome_writer_ = participant_->writer("outcome");
  certificate_reader_ = participant_->reader("certificate", this);
  residual_reader_ = participant_->reader("residual", this);
}

Planner::~Planner() {
  participant_->remove_reader(certificate_reader_);
  participant_->remove_reader(residual_reader_);
}

bool Planner::wait_matched(std::chrono::milliseconds timeout) {
  return wait_for_readers(query_writer_, 1, timeout) &&
         wait_for_readers(outcome_writer_, 1, timeout) &&
         wait_for_writers(certificate_reader_, 1, timeout) &&
         wait_for_writers(residual_reader_, 1, timeout);
}

void Planner::publish(const v1::PlanningQuery& query) {
  auto q = query;
  query_writer_->write(&q);
}
void Planner::publish(const v1::Outcome& outcome) {
  auto o = outcome;
  outcome_writer_->write(&o);
}

void Planner::on_data_available(dds::DataReader* reader) {
  dds::SampleInfo info;
  if (reader == certificate_reader_) {
    v1::Certificate c;
    while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard lock(mutex_);
      certificates_.push_back(c);
    }
  } else if (reader == residual_reader_) {
    v1::ResidualReport r;
    while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard lock(mutex_);
      residuals_.push_back(r);
    }
  }
  arrived_.notify_all();
}

std::vector<v1::Certificate> Planner::certificates(std::size_t n,
                                                   std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  arrived_.wait_for(lock, timeout, [&] { return certificates_.size() >= n; });
  return certificates_;
}

std::vector<v1::ResidualReport> Planner::residuals(std::size_t n,
                                                   std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  arrived_.wait_for(lock, timeout, [&] { return residuals_.size() >= n; });
  return residuals_;
}

std::size_t Planner::certificate_count() {
  std::lock_guard lock(mutex_);
  return certificates_.size();
}

CalibrationService::CalibrationService(const std::filesystem::path& database, int port) {
  calibration::ServerConfig c;
  c.listen = "127.0.0.1:" + std::to_string(port);
  c.database = database;
  c.insecure = true;
  c.tokens = {{"vehicle", calibration::Role::kVehicle, calibration::token_hash(kVehicleToken)},
              {"operator", calibration::Role::kOperator, calibration::token_hash(kOperatorToken)}};
  c.log_level = "warn";
  server_ = std::make_unique<calibration::CalibrationServer>(c);
  port_ = server_->port();
}

CalibrationService::~CalibrationService() { stop(); }

void CalibrationService::stop() {
  if (server_) server_->shutdown();
  server_.reset();
}

calibration::Client CalibrationService::operator_client() const {
  calibration::ConnectOptions o;
  o.address = "127.0.0.1:" + std::to_string(port_);
  o.insecure = true;
  o.token = kOperatorToken;
  return calibration::Client::connect(o);
}

}  // namespace clearcert::evaluator::testing
