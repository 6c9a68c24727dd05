// Shared pieces of the evaluator's tests: a temp dir, a DDS domain of our own per test process,
// the evaluator config pointing at the repo's QoS profiles, a planner-side participant that
// collects certificates and residual reports, and an in-process calibration server.
#pragma once

#include <condition_variable>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/server.hpp"
#include "clearcert/evaluator/config.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/v2/certificate.h"
#include "clearcert/v2/residual.h"

namespace clearcert::evaluator::testing {

inline constexpr const char* kVehicleToken = "vehicle-secret";
inline constexpr const char* kOperatorToken = "operator-secret";

struct TempDir {
  TempDir();
  ~TempDir();
  std::filesystem::path path;
};

// The core's view of a planner's own query data (independent of the wire form).
PlanningProblem problem_of(const QueryData& query);

// Calibration disabled unless `calibration_port` > 0; spool in `dir`.
EvaluatorConfig test_config(const std::filesystem::path& dir, int calibration_port = 0);
DdsSettings test_dds_settings();

// The planner's side of the topics.
class Planner : public eprosima::fastdds::dds::DataReaderListener {
 public:
  explicit Planner(const DdsSettings& settings, const std::string& name = "test-planner");
  ~Planner() override;

  // Waits for the evaluator's readers/writers to match.
  bool wait_matched(std::chrono::milliseconds timeout = std::chrono::seconds(20));
  void publish(const v2::PlanningQuery& query);
  void publish(const v2::Outcome& outcome);

  // Wait until at least n certificates / residual reports arrived; return them all.
  std::vector<v2::Certificate> certificates(
      std::size_t n, std::chrono::milliseconds timeout = std::chrono::seconds(20));
  std::vector<v2::ResidualReport> residuals(
      std::size_t n, std::chrono::milliseconds timeout = std::chrono::seconds(30));
  std::size_t certificate_count();

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;

 private:
  std::unique_ptr<DdsParticipant> participant_;
  eprosima::fastdds::dds::DataWriter* query_writer_ = nullptr;
  eprosima::fastdds::dds::DataWriter* outcome_writer_ = nullptr;
  eprosima::fastdds::dds::DataReader* certificate_reader_ = nullptr;
  eprosima::fastdds::dds::DataReader* residual_reader_ = nullptr;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<v2::Certificate> certificates_;
  std::vector<v2::ResidualReport> residuals_;
};

// A child process (posix_spawn), its stdout and stderr into `log`. The destructor kills it
// (SIGTERM, then waits).
class Process {
 public:
  Process(const std::vector<std::string>& argv, const std::filesystem::path& log,
          const std::vector<std::string>& extra_env = {});
  ~Process();
  void kill_hard();  // SIGKILL and reap: no clean-up code runs
  int wait();        // exit status
  // Waits until the log holds a line starting with `prefix`.
  bool wait_for_line(const std::string& prefix, std::chrono::milliseconds timeout);
  int pid() const { return pid_; }

 private:
  int pid_ = -1;
  std::filesystem::path log_;
};

// Writes a clearcert-evaluator YAML for `config`'s DDS, calibration and spool settings.
std::filesystem::path write_evaluator_yaml(const std::filesystem::path& dir,
                                           const EvaluatorConfig& config);

// The real calibration server, in-process, plaintext on 127.0.0.1.
class CalibrationService {
 public:
  // port 0 = ephemeral
  CalibrationService(const std::filesystem::path& database, int port = 0);
  ~CalibrationService();
  int port() const { return port_; }
  void stop();
  calibration::Client operator_client() const;

 private:
  std::unique_ptr<calibration::CalibrationServer> server_;
  int port_ = 0;
};

}  // namespace clearcert::evaluator::testing
