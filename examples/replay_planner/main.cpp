// clearcert-replay-planner: an example planner that replays recorded traffic over DDS.
//
// It builds every window of a data directory with the replay library (the loader, proposals
// and predictor of `clearcert replay`), splits the eligible sessions exactly as the replay
// does (split_sessions with the same seed), and then, in two phases — the calibration
// sessions, a pause for the operator to freeze a version and point `production` at it, the
// test sessions — publishes each window's PlanningQuery, waits for its Certificates, and
// publishes its Outcome right away (simulated time: the horizon has passed in the recording).
// The residual reports that come back become the replay's rows, and Table I is printed with
// the replay's own formatter, checked against what the certificates carried.
#include <CLI/CLI.hpp>
#include <condition_variable>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/report.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/tracks.hpp"
#include "clearcert/v2/certificate.h"
#include "replay_planner.hpp"

namespace {

namespace dds = eprosima::fastdds::dds;
namespace ev = clearcert::evaluator;
namespace rp = clearcert::replay;
namespace planner = clearcert::replay_planner;
using eprosima::fastrtps::types::ReturnCode_t;
using Key = std::pair<std::string, std::uint32_t>;  // (session, window)

// Collects the certificates of this planner identity per window and its residual reports,
// from the DDS listener thread (another planner on the same vehicle gets its own).
class Collector : public dds::DataReaderListener {
 public:
  dds::DataReader* certificates = nullptr;
  dds::DataReader* residuals = nullptr;
  std::string identity;  // planner_fingerprint

  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    if (ev::reads_topic(reader, ev::kCertificateTopic)) {
      clearcert::v2::Certificate c;
      while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || c.planner_fingerprint() != identity) continue;
        std::lock_guard lock(mutex_);
        by_window_[{c.session_id(), c.window_id()}].push_back(c);
      }
    } else if (ev::reads_topic(reader, ev::kResidualTopic)) {
      clearcert::v2::ResidualReport r;
      while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || r.planner_fingerprint() != identity) continue;
        std::lock_guard lock(mutex_);
        reports_.push_back(r);
      }
    }
    arrived_.notify_all();
  }

  // The last `n` certificates of a window, once at least `after + n` arrived.
  std::vector<clearcert::v2::Certificate> wait_certificates(const Key& key, std::size_t after,
                                                            std::size_t n,
                                                            std::chrono::seconds timeout) {
    std::unique_lock lock(mutex_);
    if (!arrived_.wait_for(lock, timeout, [&] { return by_window_[key].size() >= after + n; })) {
      throw std::runtime_error("no certificate for " + key.first + " #" +
                               std::to_string(key.second) + " within the timeout");
    }
    const auto& all = by_window_[key];
    return {all.end() - static_cast<std::ptrdiff_t>(n), all.end()};
  }

  std::size_t count(const Key& key) {
    std::lock_guard lock(mutex_);
    return by_window_[key].size();
  }

  std::vector<clearcert::v2::ResidualReport> wait_reports(std::size_t n,
                                                          std::chrono::seconds timeout) {
    std::unique_lock lock(mutex_);
    arrived_.wait_for(lock, timeout, [&] { return reports_.size() >= n; });
    return reports_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::map<Key, std::vector<clearcert::v2::Certificate>> by_window_;
  std::vector<clearcert::v2::ResidualReport> reports_;
};

struct Options {
  std::string data;
  std::string replay_config;
  std::uint64_t seed = 1;
  int domain_id = 0;
  std::string qos_file = "deploy/qos/clearcert.xml";
  std::string vehicle = "replay-planner";
  std::string out = "demo-out";
  std::string continue_file;
  int timeout_seconds = 120;
  std::string security_dir;  // make-pki.sh output; identity "planner"
  std::string identity = "planner";
  bool skip_bad_tracks = false;
};

struct Phase {
  std::size_t windows = 0;
  std::vector<clearcert::v2::Certificate> certificates;  // the final ones, per window
};

class Planner {
 public:
  Planner(const Options& o, const rp::ReplayConfig& config)
      : options_(o),
        config_(config),
        identity_(clearcert::planner_fingerprint(rp::planner_config(config))),
        timeout_(o.timeout_seconds) {
    collector_.identity = identity_;
    ev::DdsSettings settings;
    settings.domain_id = o.domain_id;
    settings.qos_file = o.qos_file;
    if (!o.security_dir.empty()) {
      settings.security = ev::make_pki_identity(o.security_dir, o.identity);
    }
    participant_ = std::make_unique<ev::DdsParticipant>(settings, "clearcert-replay-planner");
    participant_->register_clearcert_topics();
    query_writer_ = participant_->writer("query");
    outcome_writer_ = participant_->writer("outcome");
    collector_.certificates = participant_->reader("certificate", &collector_);
    collector_.residuals = participant_->reader("residual", &collector_);
    const auto wait = std::chrono::milliseconds(1000 * o.timeout_seconds);
    if (!ev::wait_for_readers(query_writer_, 1, wait) ||
        !ev::wait_for_readers(outcome_writer_, 1, wait) ||
        !ev::wait_for_writers(collector_.certificates, 1, wait) ||
        !ev::wait_for_writers(collector_.residuals, 1, wait)) {
      throw std::runtime_error("no evaluator matched on DDS domain " + std::to_string(o.domain_id));
    }
  }

  ~Planner() {
    participant_->remove_reader(collector_.certificates);
    participant_->remove_reader(collector_.residuals);
  }

  // Replays the windows of the sessions in `sessions`. With `until_certified`, the first
  // window is re-planned until every pipeline's certificate is OK (the evaluator has picked up
  // the operator's new version).
  Phase replay(const std::set<std::string>& sessions, bool until_certified) {
    Phase phase;
    rp::LoadOptions load;
    load.skip_bad_tracks = config_.skip_bad_tracks;
    // Only the sessions of this phase are built (the other half would be wasted work); the
    // order is the replay's: recordings by path, sessions in time order.
    for (const auto& file : rp::find_track_files(options_.data)) {
      const rp::Recording rec = rp::load_recording(file, load);
      for (const rp::Session& session : rp::split_recording(rec, config_.scenario.sessions)) {
        if (sessions.count(session.id) == 0) continue;
        for (const rp::Window& w : rp::build_session_windows(rec, session, config_.scenario)) {
          replay_window(w, until_certified && phase.windows == 0, phase);
        }
      }
    }
    return phase;
  }

  // One window: its query, its certificates, its outcome. With `until_certified` the window is
  // re-planned until every pipeline's certificate is OK.
  void replay_window(const rp::Window& w, bool until_certified, Phase& phase) {
    const std::size_t statistics = config_.statistics.size();
    const Key key{w.query.session, w.query.window};
    clearcert::v2::PlanningQuery query =
        ev::to_message(planner::query_data(w.query, options_.vehicle, identity_));
    std::vector<clearcert::v2::Certificate> got;
    const auto start = std::chrono::steady_clock::now();
    for (;;) {
      const std::size_t before = collector_.count(key);
      query_writer_->write(&query);
      got = collector_.wait_certificates(key, before, statistics, timeout_);
      const bool all_ok = std::all_of(
          got.begin(), got.end(), [](const auto& c) { return c.status() == clearcert::v2::OK; });
      if (!until_certified || all_ok) break;
      if (std::chrono::steady_clock::now() - start > timeout_) {
        throw std::runtime_error("the evaluator did not pick up a calibration version: " +
                                 got.front().reason());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    for (auto& c : got) phase.certificates.push_back(std::move(c));
    clearcert::v2::Outcome outcome = ev::to_message(
        options_.vehicle, w.query.session, w.query.window, planner::logged_data(w.outcome));
    outcome_writer_->write(&outcome);
    ++phase.windows;
  }

  // Residual rows of the given sessions, once `expected` of them (in total) arrived.
  std::vector<rp::ResidualRow> rows(const std::set<std::string>& sessions, const std::string& split,
                                    std::size_t expected_total) {
    const auto reports = collector_.wait_reports(expected_total, timeout_);
    std::vector<rp::ResidualRow> out;
    std::set<std::tuple<std::string, std::uint32_t, std::string>> seen;
    for (const auto& r : reports) {
      if (sessions.count(r.session_id()) == 0) continue;
      if (!seen.insert({r.session_id(), r.window_id(), r.statistic()}).second) continue;
      out.push_back(planner::residual_row(r, split));
    }
    return out;
  }

 private:
  Options options_;
  rp::ReplayConfig config_;
  std::string identity_;
  std::chrono::seconds timeout_;
  std::unique_ptr<ev::DdsParticipant> participant_;
  dds::DataWriter* query_writer_ = nullptr;
  dds::DataWriter* outcome_writer_ = nullptr;
  Collector collector_;
};

void write_file(const std::filesystem::path& p, const std::string& text) {
  const auto tmp = p.string() + ".tmp";
  std::ofstream(tmp) << text;
  std::filesystem::rename(tmp, p);
}

// The certificates must agree with the table: same q̂ at their η, and as many certified.
bool check_against_certificates(const std::vector<rp::TableRow>& table,
                                const std::vector<clearcert::v2::Certificate>& certificates) {
  bool ok = true;
  std::map<std::string, std::pair<std::size_t, double>> by_statistic;  // certified, q̂
  double eta = 0;
  for (const auto& c : certificates) {
    auto& [certified, q_hat] = by_statistic[c.statistic()];
    certified += c.certified() ? 1 : 0;
    q_hat = c.q_hat();
    eta = c.eta();
  }
  for (const auto& row : table) {
    if (std::abs(row.eta - eta) > 1e-12) continue;
    const auto& [certified, q_hat] = by_statistic[row.statistic];
    const bool same = q_hat == row.q_hat && certified == row.metrics.certificate_rate.successes;
    std::cerr << "check " << row.statistic << " eta " << row.eta << ": service q_hat " << q_hat
              << " vs table " << row.q_hat << ", certified " << certified << " vs table "
              << row.metrics.certificate_rate.successes << (same ? "  ok" : "  MISMATCH") << "\n";
    ok = ok && same;
  }
  return ok;
}

int run(const Options& o) {
  rp::ReplayConfig config;
  if (!o.replay_config.empty()) config = rp::load_config(o.replay_config, config);
  config.seed = o.seed;
  config.skip_bad_tracks = config.skip_bad_tracks || o.skip_bad_tracks;
  rp::validate(config);
  std::filesystem::create_directories(o.out);

  rp::LoadOptions load;
  load.skip_bad_tracks = config.skip_bad_tracks;
  const rp::Split split =
      rp::split_sessions(planner::eligible_sessions(o.data, config.scenario, load), config.seed);
  const std::set<std::string> calibration(split.calibration.begin(), split.calibration.end());
  const std::set<std::string> test(split.test.begin(), split.test.end());
  std::cerr << "replay-planner: " << calibration.size() << " calibration and " << test.size()
            << " test sessions (seed " << config.seed << "), planner identity "
            << clearcert::planner_fingerprint(rp::planner_config(config)) << "\n";

  Planner vehicle_planner(o, config);
  const std::size_t statistics = config.statistics.size();

  const Phase cal = vehicle_planner.replay(calibration, false);
  const auto cal_rows = vehicle_planner.rows(calibration, "calibration", cal.windows * statistics);
  std::cerr << "replay-planner: calibration phase: " << cal.windows << " windows, "
            << cal_rows.size() << " residuals acknowledged by the calibration service\n";
  rp::StudyResult cal_result;
  cal_result.rows = cal_rows;
  write_file(std::filesystem::path(o.out) / "calibration-residuals.csv",
             rp::residuals_csv(cal_result));
  std::cout << "calibration-done" << std::endl;

  if (!o.continue_file.empty()) {
    std::cerr << "replay-planner: waiting for " << o.continue_file
              << " (freeze a version and point production at it)\n";
    while (!std::filesystem::exists(o.continue_file)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  const Phase tst = vehicle_planner.replay(test, !o.continue_file.empty());
  const auto test_rows =
      vehicle_planner.rows(test, "test", cal.windows * statistics + tst.windows * statistics);
  std::cerr << "replay-planner: test phase: " << tst.windows << " windows, " << test_rows.size()
            << " residuals\n";

  std::vector<std::string> names;
  for (const auto& s : config.statistics) names.push_back(clearcert::statistic_name(s));
  const auto table = rp::table_one(cal_rows, test_rows, names, config.etas, config.rho);
  const std::string text = rp::format_table_one(table);
  std::cout << text;
  write_file(std::filesystem::path(o.out) / "table1.md", text);
  rp::StudyResult test_result;
  test_result.rows = test_rows;
  write_file(std::filesystem::path(o.out) / "test-residuals.csv", rp::residuals_csv(test_result));

  if (cal_rows.size() != cal.windows * statistics || test_rows.size() != tst.windows * statistics) {
    std::cerr << "replay-planner: missing residuals\n";
    return 3;
  }
  if (!o.continue_file.empty() && !check_against_certificates(table, tst.certificates)) return 3;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"clearcert-replay-planner: replays recorded traffic as PlanningQuery messages"};
  Options o;
  app.add_option("--data", o.data,
                 "directory of track files in the INTERACTION format (recorded, or a SUMO world "
                 "from `clearcert simulate`)")
      ->required();
  app.add_option("--config", o.replay_config, "replay JSON overrides (as for clearcert replay)");
  app.add_option("--seed", o.seed, "calibration/test split seed")->capture_default_str();
  app.add_option("--domain-id", o.domain_id, "DDS domain id")->capture_default_str();
  app.add_option("--qos-file", o.qos_file, "Fast DDS XML profiles")->capture_default_str();
  app.add_option("--vehicle", o.vehicle, "vehicle id of the queries")->capture_default_str();
  app.add_option("--out", o.out,
                 "where calibration-residuals.csv, test-residuals.csv and "
                 "table1.md go")
      ->capture_default_str();
  app.add_option("--continue-file", o.continue_file,
                 "after the calibration phase, wait until this file exists, then replay the test "
                 "sessions only once the evaluator certifies (the operator froze a version)");
  app.add_option("--timeout", o.timeout_seconds,
                 "seconds to wait for matching, certificates, "
                 "residuals")
      ->capture_default_str();
  app.add_option("--security-dir", o.security_dir,
                 "DDS Security on, with the files deploy/dds-security/make-pki.sh wrote here");
  app.add_option("--identity", o.identity, "participant name in --security-dir")
      ->capture_default_str();
  app.add_flag("--skip-bad-tracks", o.skip_bad_tracks, "skip malformed tracks instead of failing");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const clearcert::InvalidArgument& e) {
    std::cerr << "clearcert-replay-planner: invalid argument: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "clearcert-replay-planner: " << e.what() << "\n";
    return 1;
  }
}
