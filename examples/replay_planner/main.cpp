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
#include <algorithm>
#include <condition_variable>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <tuple>

#include "clearcert/config/command_line.hpp"
#include "clearcert/error.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/map_lookup.hpp"
#include "clearcert/replay/map_pipeline.hpp"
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

// A residual report of this run's query: its window, the pipeline's statistic and the
// fingerprint its certificate carried.
using ReportKey = std::tuple<std::string, std::uint32_t, std::string, std::string>;

bool rejected(const clearcert::v2::Certificate& c) {
  return c.status() == clearcert::v2::INVALID_QUERY || c.status() == clearcert::v2::INTERNAL_ERROR;
}

const char* status_name(clearcert::v2::CertificateStatus s) {
  switch (s) {
    case clearcert::v2::OK:
      return "OK";
    case clearcert::v2::NO_CALIBRATION:
      return "NO_CALIBRATION";
    case clearcert::v2::STALE_CALIBRATION:
      return "STALE_CALIBRATION";
    case clearcert::v2::INVALID_QUERY:
      return "INVALID_QUERY";
    case clearcert::v2::INTERNAL_ERROR:
      break;
  }
  return "INTERNAL_ERROR";
}

// "nominal OK; cvar0.30 NO_CALIBRATION (calibration_version: …)"
std::string describe(const std::vector<clearcert::v2::Certificate>& certificates) {
  std::string out;
  for (const auto& c : certificates) {
    if (!out.empty()) out += "; ";
    out += c.statistic() + " " + status_name(c.status());
    if (!c.reason().empty()) out += " (" + c.reason() + ")";
  }
  return out.empty() ? "none" : out;
}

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
        // Only a window this run has queried: the reports the residual topic (TRANSIENT_LOCAL)
        // hands a new reader come before any query, an earlier run's of the same sessions too.
        if (queried_.count({r.session_id(), r.window_id()}) == 0) continue;
        reports_.insert_or_assign({r.session_id(), r.window_id(), r.statistic(), r.fingerprint()},
                                  r);
      }
    }
    arrived_.notify_all();
  }

  // The certificates of a window that arrived after the first `after`, once there is one of
  // every statistic in `expected`, or the evaluator rejected the query, or the timeout passed.
  std::vector<clearcert::v2::Certificate> wait_certificates(
      const Key& key, std::size_t after, const std::vector<std::string>& expected,
      std::chrono::seconds timeout) {
    std::unique_lock lock(mutex_);
    const auto all_answered = [&] {
      const auto& all = by_window_[key];
      std::set<std::string> got;
      for (std::size_t i = after; i < all.size(); ++i) got.insert(all[i].statistic());
      return std::all_of(expected.begin(), expected.end(),
                         [&](const std::string& s) { return got.count(s) != 0; });
    };
    const auto any_rejected = [&] {
      const auto& all = by_window_[key];
      return std::any_of(all.begin() + static_cast<std::ptrdiff_t>(std::min(after, all.size())),
                         all.end(), rejected);
    };
    arrived_.wait_for(lock, timeout, [&] { return all_answered() || any_rejected(); });
    // A rejected query is answered for every pipeline at once: the others follow within
    // moments, and the failure message gives each one's reason.
    if (any_rejected() && !all_answered()) {
      arrived_.wait_for(lock, std::chrono::seconds(1), all_answered);
    }
    const auto& all = by_window_[key];
    return {all.begin() + static_cast<std::ptrdiff_t>(std::min(after, all.size())), all.end()};
  }

  std::size_t count(const Key& key) {
    std::lock_guard lock(mutex_);
    return by_window_[key].size();
  }

  // Before the window's first query: its residual reports count from now on.
  void querying(const Key& key) {
    std::lock_guard lock(mutex_);
    queried_.insert(key);
  }

  // The reports of `expected` that arrived, once all did or the timeout passed. Reports of
  // other queries — an earlier run's, which the residual topic (TRANSIENT_LOCAL) hands a new
  // reader at once, or other statistics the evaluator runs — are never counted.
  std::map<ReportKey, clearcert::v2::ResidualReport> wait_reports(
      const std::vector<ReportKey>& expected, std::chrono::seconds timeout) {
    std::unique_lock lock(mutex_);
    arrived_.wait_for(lock, timeout, [&] {
      return std::all_of(expected.begin(), expected.end(),
                         [&](const ReportKey& k) { return reports_.count(k) != 0; });
    });
    std::map<ReportKey, clearcert::v2::ResidualReport> out;
    for (const auto& k : expected) {
      if (auto it = reports_.find(k); it != reports_.end()) out.emplace(k, it->second);
    }
    return out;
  }

 private:
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::map<Key, std::vector<clearcert::v2::Certificate>> by_window_;
  std::map<ReportKey, clearcert::v2::ResidualReport> reports_;
  std::set<Key> queried_;
};

struct Options {
  std::string data;
  std::string replay_config;
  std::int64_t seed = 1;
  int domain_id = 0;
  std::string qos_file = "deploy/qos/clearcert.xml";
  std::string vehicle = "replay-planner";
  std::string out = "demo-out";
  std::string continue_file;
  int timeout_seconds = 120;
  std::string security_dir;  // a make-pki.sh bundle, OUT/<identity>; identity "planner"
  std::string identity = "planner";
  bool skip_bad_tracks = false;
  std::string maps;  // as clearcert replay's --maps and --no-maps
  bool no_maps = false;
};

struct Phase {
  std::size_t windows = 0;
  std::vector<clearcert::v2::Certificate> certificates;  // the final ones, per window
  std::vector<ReportKey> expected_reports;  // one per certificate: its window's residual
};

class Planner {
 public:
  Planner(const Options& o, const rp::ReplayConfig& config)
      : options_(o),
        config_(config),
        identity_(clearcert::planner_fingerprint(rp::planner_config(config))),
        timeout_(o.timeout_seconds) {
    for (const auto& s : config.statistics) statistics_.push_back(clearcert::statistic_name(s));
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
        const auto map =
            config_.scenario.maps.mode == rp::MapMode::kOn ? maps_.get(file, rec.site) : nullptr;
        for (const rp::Window& w :
             rp::build_session_windows(rec, session, config_.scenario, map.get())) {
          replay_window(w, until_certified && phase.windows == 0, phase);
        }
      }
    }
    return phase;
  }

  // One window: its query, its certificates, its outcome. With `until_certified` the window is
  // re-planned until every pipeline's certificate is OK.
  void replay_window(const rp::Window& w, bool until_certified, Phase& phase) {
    const Key key{w.query.session, w.query.window};
    clearcert::v2::PlanningQuery query =
        ev::to_message(planner::query_data(w.query, options_.vehicle, identity_));
    std::vector<clearcert::v2::Certificate> got;
    collector_.querying(key);
    const auto start = std::chrono::steady_clock::now();
    for (;;) {
      const std::size_t before = collector_.count(key);
      query_writer_->write(&query);
      got = expected_certificates(key,
                                  collector_.wait_certificates(key, before, statistics_, timeout_));
      const bool all_ok = std::all_of(
          got.begin(), got.end(), [](const auto& c) { return c.status() == clearcert::v2::OK; });
      if (!until_certified || all_ok) break;
      if (std::chrono::steady_clock::now() - start > timeout_) {
        throw std::runtime_error("the evaluator did not pick up a calibration version within " +
                                 std::to_string(timeout_.count()) + " s: " + describe(got));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    for (auto& c : got) {
      phase.expected_reports.emplace_back(c.session_id(), c.window_id(), c.statistic(),
                                          c.fingerprint());
      phase.certificates.push_back(std::move(c));
    }
    clearcert::v2::Outcome outcome = ev::to_message(
        options_.vehicle, w.query.session, w.query.window, planner::logged_data(w.outcome));
    outcome_writer_->write(&outcome);
    ++phase.windows;
  }

  // One certificate per statistic of this planner's configuration, in its order; a rejected
  // query, or a statistic without a certificate, is an error saying what did arrive.
  std::vector<clearcert::v2::Certificate> expected_certificates(
      const Key& key, const std::vector<clearcert::v2::Certificate>& arrived) const {
    const std::string where = key.first + " #" + std::to_string(key.second);
    if (std::any_of(arrived.begin(), arrived.end(), rejected)) {
      throw std::runtime_error("the evaluator rejected the query of " + where + ": " +
                               describe(arrived));
    }
    std::vector<clearcert::v2::Certificate> out;
    std::vector<std::string> missing;
    for (const auto& statistic : statistics_) {
      auto it = std::find_if(arrived.rbegin(), arrived.rend(),
                             [&](const auto& c) { return c.statistic() == statistic; });
      if (it == arrived.rend()) {
        missing.push_back(statistic);
      } else {
        out.push_back(*it);
      }
    }
    if (!missing.empty()) {
      std::string names;
      for (const auto& m : missing) names += (names.empty() ? "" : ", ") + m;
      throw std::runtime_error(
          "the query of " + where + " got certificates for " + std::to_string(out.size()) + " of " +
          std::to_string(statistics_.size()) + " pipelines within " +
          std::to_string(timeout_.count()) + " s: " + describe(arrived) + "; none for " + names +
          " (does the evaluator run them? its pipeline.statistics)");
    }
    return out;
  }

  // The residual rows of a phase, as the reports of its own queries came back; `missing`
  // says which did not, per pipeline (empty when none is missing).
  std::vector<rp::ResidualRow> rows(const Phase& phase, const std::string& split,
                                    std::string& missing) {
    const auto reports = collector_.wait_reports(phase.expected_reports, timeout_);
    std::vector<rp::ResidualRow> out;
    std::map<std::string, std::pair<std::size_t, std::size_t>> per_statistic;  // got, expected
    for (const auto& key : phase.expected_reports) {
      auto& [got, expected] = per_statistic[std::get<2>(key)];
      ++expected;
      if (auto it = reports.find(key); it != reports.end()) {
        ++got;
        out.push_back(planner::residual_row(it->second, split));
      }
    }
    missing.clear();
    if (out.size() < phase.expected_reports.size()) {
      missing = std::to_string(out.size()) + " of " +
                std::to_string(phase.expected_reports.size()) + " residuals acknowledged within " +
                std::to_string(timeout_.count()) + " s (";
      for (const auto& [statistic, counts] : per_statistic) {
        missing += statistic + " " + std::to_string(counts.first) + "/" +
                   std::to_string(counts.second) +
                   (statistic == per_statistic.rbegin()->first ? "" : ", ");
      }
      missing +=
          "). The evaluator reports a residual once the calibration service acknowledged it: is "
          "its calibration enabled and the service reachable (its log says)? A window it has "
          "stored already, from an earlier run of the same sessions, is not shipped again";
    }
    return out;
  }

 private:
  Options options_;
  rp::ReplayConfig config_;
  rp::SiteMaps maps_{config_.scenario.maps.dir};
  std::string identity_;
  std::vector<std::string> statistics_;  // statistic_name of each pipeline this planner expects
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

// Every option is checked before any work: a domain over 232 made Fast DDS end the process
// with no message, and a negative seed wrapped to 2^64 − 1.
void validate(const Options& o) {
  ev::validate_domain_id(o.domain_id, "--domain-id");
  clearcert::require(o.seed >= 0, "--seed", "must be non-negative");
  clearcert::require(o.timeout_seconds > 0, "--timeout", "must be positive (seconds)");
}

int run(const Options& o) {
  validate(o);
  rp::ReplayConfig config;
  // The planner clearcert replay runs on the same data: map-aware when every site has a map.
  config.scenario.maps.mode = rp::MapMode::kAuto;
  if (!o.replay_config.empty()) config = rp::load_config(o.replay_config, config);
  config.seed = static_cast<std::uint64_t>(o.seed);
  config.skip_bad_tracks = config.skip_bad_tracks || o.skip_bad_tracks;
  if (o.no_maps) config.scenario.maps.mode = rp::MapMode::kOff;
  if (!o.maps.empty()) {
    config.scenario.maps.mode = rp::MapMode::kOn;
    config.scenario.maps.dir = o.maps;
  }
  rp::validate(config);
  config = rp::resolve_maps(config, o.data);
  std::filesystem::create_directories(o.out);

  rp::LoadOptions load;
  load.skip_bad_tracks = config.skip_bad_tracks;
  const rp::Split split =
      rp::split_sessions(planner::eligible_sessions(o.data, config.scenario, load), config.seed);
  const std::set<std::string> calibration(split.calibration.begin(), split.calibration.end());
  const std::set<std::string> test(split.test.begin(), split.test.end());
  std::cerr << "replay-planner: " << calibration.size() << " calibration and " << test.size()
            << " test sessions (seed " << config.seed << "), maps "
            << rp::map_mode_name(config.scenario.maps.mode) << ", planner identity "
            << clearcert::planner_fingerprint(rp::planner_config(config)) << "\n";

  Planner vehicle_planner(o, config);
  std::string missing;

  const Phase cal = vehicle_planner.replay(calibration, false);
  const auto cal_rows = vehicle_planner.rows(cal, "calibration", missing);
  std::cerr << "replay-planner: calibration phase: " << cal.windows << " windows, "
            << cal_rows.size() << " residuals acknowledged by the calibration service\n";
  if (!missing.empty()) {  // a version frozen from part of them would not be the replay's
    std::cerr << "replay-planner: calibration phase: " << missing << "\n";
    return 3;
  }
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
  const auto test_rows = vehicle_planner.rows(tst, "test", missing);
  std::cerr << "replay-planner: test phase: " << tst.windows << " windows, " << test_rows.size()
            << " residuals\n";

  std::vector<std::string> names;
  for (const auto& s : config.statistics) names.push_back(clearcert::statistic_name(s));
  // The replay's own session bootstrap, so that the table is `clearcert replay`'s.
  const auto table = rp::table_one(cal_rows, test_rows, names, config.etas, config.rho,
                                   rp::session_bootstrap(config));
  const std::string text = rp::format_table_one(table);
  std::cout << text;
  write_file(std::filesystem::path(o.out) / "table1.md", text);
  rp::StudyResult test_result;
  test_result.rows = test_rows;
  write_file(std::filesystem::path(o.out) / "test-residuals.csv", rp::residuals_csv(test_result));

  if (!missing.empty()) {
    std::cerr << "replay-planner: test phase: " << missing << "\n";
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
                 "DDS Security on, with the participant's bundle deploy/dds-security/make-pki.sh "
                 "wrote (OUT/<identity>)");
  app.add_option("--identity", o.identity, "participant name in --security-dir")
      ->capture_default_str();
  app.add_flag("--skip-bad-tracks", o.skip_bad_tracks, "skip malformed tracks instead of failing");
  auto* maps = app.add_option("--maps", o.maps,
                              "directory of the sites' maps, as for clearcert replay (default: "
                              "<data>/maps/); with maps the planner follows lane routes at the "
                              "speed limit")
                   ->check(CLI::ExistingDirectory);
  app.add_flag("--no-maps", o.no_maps, "the map-less planner even where maps are found")
      ->excludes(maps);
  if (const auto stop =
          clearcert::config::parse_command_line(app, argc, argv, "clearcert-replay-planner")) {
    return *stop;
  }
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
