#include "harness.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

#include "clearcert/calibration/config.hpp"
#include "dds_test_domain.hpp"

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

PlanningProblem problem_of(const QueryData& q) {
  PlanningProblem p;
  p.candidates = EgoCandidates{q.candidate_count, q.steps, q.candidates, q.ego_box};
  p.predicted =
      AgentFutures{q.futures, q.agent_count, q.steps, q.predicted, q.agent_boxes, q.valid};
  p.step_seconds = q.step_seconds;
  p.native_index = q.native_index;
  p.native_scores = q.native_scores;
  return p;
}

DdsSettings test_dds_settings() {
  DdsSettings s;
  s.domain_id = clearcert::testing::dds_test_domain();
  s.qos_file = std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/qos/clearcert.xml";
  return s;
}

EvaluatorConfig test_config(const std::filesystem::path& dir, int calibration_port) {
  EvaluatorConfig c;
  c.dds = test_dds_settings();
  c.spool.path = dir / "spool.sqlite";
  c.spool.retry_seconds = 0.2;
  c.spool.linger_seconds =
      0;  // each outcome's residuals ship at once (a test of the linger sets it)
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

void Planner::publish(const v2::PlanningQuery& query) {
  auto q = query;
  query_writer_->write(&q);
}
void Planner::publish(const v2::Outcome& outcome) {
  auto o = outcome;
  outcome_writer_->write(&o);
}

void Planner::on_data_available(dds::DataReader* reader) {
  dds::SampleInfo info;
  if (reads_topic(reader, kCertificateTopic)) {
    v2::Certificate c;
    while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard lock(mutex_);
      certificates_.push_back(c);
    }
  } else if (reads_topic(reader, kResidualTopic)) {
    v2::ResidualReport r;
    while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard lock(mutex_);
      residuals_.push_back(r);
    }
  }
  arrived_.notify_all();
}

std::vector<v2::Certificate> Planner::certificates(std::size_t n,
                                                   std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  arrived_.wait_for(lock, timeout, [&] { return certificates_.size() >= n; });
  return certificates_;
}

std::vector<v2::ResidualReport> Planner::residuals(std::size_t n,
                                                   std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  arrived_.wait_for(lock, timeout, [&] { return residuals_.size() >= n; });
  return residuals_;
}

std::size_t Planner::certificate_count() {
  std::lock_guard lock(mutex_);
  return certificates_.size();
}

Process::Process(const std::vector<std::string>& argv, const std::filesystem::path& log,
                 const std::vector<std::string>& extra_env)
    : log_(log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
  for (const auto& e : extra_env) env_strings.push_back(e);
  std::vector<char*> env;
  for (auto& e : env_strings) env.push_back(e.data());
  env.push_back(nullptr);
  if (posix_spawn(&pid_, args[0], &actions, nullptr, args.data(), env.data()) != 0) pid_ = -1;
  posix_spawn_file_actions_destroy(&actions);
  if (pid_ < 0) throw std::runtime_error("cannot start " + argv[0]);
}

Process::~Process() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  wait();
}

void Process::kill_hard() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  wait();
}

int Process::wait() {
  if (pid_ <= 0) return -1;
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

bool Process::wait_for_line(const std::string& prefix, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(log_);
    for (std::string line; std::getline(in, line);) {
      if (line.rfind(prefix, 0) == 0) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::filesystem::path write_evaluator_yaml(const std::filesystem::path& dir,
                                           const EvaluatorConfig& c) {
  std::ostringstream y;
  y << "log_level: info\n"
    << "dds: {domain_id: " << c.dds.domain_id << ", qos_file: " << c.dds.qos_file.string() << "}\n"
    << "calibration: {enabled: " << (c.calibration.enabled ? "true" : "false") << ", address: \""
    << c.calibration.address << "\", insecure: true, token: \"" << c.calibration.token
    << "\", reconnect_seconds: " << c.calibration.reconnect_seconds
    << ", stale_after_seconds: " << c.calibration.stale_after_seconds << "}\n"
    << "spool: {path: " << c.spool.path.string() << ", retry_seconds: " << c.spool.retry_seconds
    << ", linger_seconds: " << c.spool.linger_seconds << "}\n";
  if (!c.metrics_listen.empty()) y << "metrics_listen: \"" << c.metrics_listen << "\"\n";
  const auto path = dir / "evaluator.yaml";
  std::ofstream(path) << y.str();
  return path;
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
