// `clearcert calib submit|freeze|get|versions|alias|watch|monitor|evaluate`: the operator's client of
// the calibration service (docs/calibration-service.md). Connection settings come from flags
// or the environment (CLEARCERT_CALIBRATION_ADDRESS, CLEARCERT_TOKEN); errors of the service
// (RpcError) propagate to main(), which prints them and exits non-zero.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/residuals_csv.hpp"
#include "clearcert/error.hpp"
#include "commands.hpp"
#include "options.hpp"

namespace clearcert::cli {
namespace {

namespace cal = clearcert::calibration;

struct Connection {
  std::string address = "127.0.0.1:50051";
  std::string token;
  std::string ca_file;
  std::string server_name;
  bool insecure = false;
  int deadline_ms = 30'000;

  cal::Client connect() const {
    cal::ConnectOptions o;
    o.address = address;
    o.address_option = "--address";
    o.token = token;
    o.insecure = insecure;
    o.tls_server_name = server_name;
    o.deadline = std::chrono::milliseconds(deadline_ms);
    if (!ca_file.empty()) {
      std::ifstream in(ca_file);
      require(in.good(), "--ca-cert", "cannot read " + ca_file);
      std::ostringstream pem;
      pem << in.rdbuf();
      o.root_certificate_pem = pem.str();
      // gRPC takes any text and fails every call with an unrelated "empty address list".
      require(o.root_certificate_pem.find("-----BEGIN CERTIFICATE-----") != std::string::npos,
              "--ca-cert", ca_file + " holds no PEM certificate");
    }
    return cal::Client::connect(o);
  }
};

// The session selection flags shared by freeze and evaluate.
struct Selection {
  std::vector<std::string> sessions;
  std::string sessions_csv;  // sessions of a residuals.csv, optionally of one split
  std::string split;
  std::string tag;  // key=value
  std::vector<double> time_range;

  void add_to(CLI::App* app) {
    app->add_option("--sessions", sessions, "explicit session list")->delimiter(',');
    app->add_option("--sessions-from", sessions_csv,
                    "the sessions of a residuals.csv (with --split: of that split only)");
    app->add_option("--split", split, "with --sessions-from: e.g. calibration or test");
    app->add_option("--tag", tag, "site=NAME or city=NAME");
    app->add_option("--time-range", time_range,
                    "START END: sessions whose plan times all lie in [START, END)")
        ->expected(2);
  }

  cal::SessionSelection get() const {
    require(split.empty() || !sessions_csv.empty(), "--split",
            "selects a split of --sessions-from FILE, which is not given");
    const int given =
        !sessions.empty() + !sessions_csv.empty() + !tag.empty() + !time_range.empty();
    require(given <= 1, "selection",
            "give at most one of --sessions, --sessions-from, --tag, --time-range");
    if (!sessions.empty()) return cal::SessionList{sessions};
    if (!sessions_csv.empty()) {
      std::ifstream in(sessions_csv);
      require(in.good(), "--sessions-from", "cannot read " + sessions_csv);
      const cal::ResidualsCsv csv = cal::read_residuals_csv(in);
      require(split.empty() || csv.has_split, "--split",
              sessions_csv + " has no split column to select " + split + " from");
      std::vector<std::string> out;
      for (std::size_t i = 0; i < csv.records.size(); ++i) {
        if (split.empty() || csv.splits[i] == split) out.push_back(csv.records[i].session);
      }
      std::sort(out.begin(), out.end());
      out.erase(std::unique(out.begin(), out.end()), out.end());
      require(!out.empty(), "--sessions-from",
              "no sessions" + (split.empty() ? "" : " of split " + split));
      return cal::SessionList{out};
    }
    if (!tag.empty()) {
      const std::size_t eq = tag.find('=');
      require(eq != std::string::npos, "--tag", "must be key=value");
      return cal::TagSelection{tag.substr(0, eq), tag.substr(eq + 1)};
    }
    if (!time_range.empty()) return cal::TimeRange{time_range[0], time_range[1]};
    return cal::AllSessions{};
  }
};

std::string k_text(const std::optional<std::uint64_t>& k) {
  return k ? std::to_string(*k) : "none";
}

// Shortest round-trip form: what is printed reads back as the exact q̂.
std::string num(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : "?";
}

void print_version(const cal::VersionInfo& v) {
  std::cout << "version " << v.version << "  fingerprint " << v.fingerprint << "  statistic "
            << v.statistic << "  n " << v.n << "  windows " << v.windows << "  created_at_unix_ms "
            << v.created_at_unix_ms << "  selection " << v.selection;
  if (!v.note.empty()) std::cout << "  note \"" << v.note << "\"";
  std::cout << "\n";
  for (const cal::Quantile& q : v.quantiles) {
    std::cout << "  eta " << num(q.eta) << "  k " << k_text(q.k) << "  q_hat " << num(q.q_hat)
              << "\n";
  }
  for (const std::string& s : v.sessions) std::cout << "  session " << s << "\n";
}

// The interval's kind after its bounds: "wilson", or e.g. "session_bootstrap over 40 sessions,
// 2000 resamples" (docs/calibration-service.md, "Which interval each rate carries").
void print_proportion(const char* name, const cal::Proportion& p) {
  std::cout << name << " " << p.value << "  (" << p.successes << "/" << p.trials << ", 95% CI ["
            << p.lower << ", " << p.upper << "] " << clearcert::interval_name(p.interval.kind);
  if (p.interval.kind != clearcert::IntervalKind::kWilson) {
    std::cout << " over " << p.interval.sessions << " sessions";
  }
  if (p.interval.resamples > 0) std::cout << ", " << p.interval.resamples << " resamples";
  std::cout << ")\n";
}

// Owns the options of every subcommand; the callbacks read them after parsing.
struct CalibOptions {
  Connection connection;
  Selection selection;
  std::string csv;
  std::string vehicle = "replay";
  std::string city;
  std::size_t batch = 1000;
  bool skip_non_finite = false;
  std::string fingerprint;
  std::string statistic;
  std::vector<double> etas;
  double eta = 0;
  double rho = 0;
  std::string note;
  std::uint64_t version = 0;
  std::string alias;
  bool with_sessions = false;
  bool exclude_calibration = false;
  int count = 0;
  bool follow = false;
  bool fail_on_alarm = false;
};

void submit(const CalibOptions& o) {
  std::ifstream in(o.csv);
  require(in.good(), "residuals.csv", "cannot read " + o.csv);
  cal::ResidualsCsv csv = cal::read_residuals_csv(in, {o.vehicle, o.city});
  const std::size_t skipped = o.skip_non_finite ? cal::erase_non_finite(csv) : 0;
  require(skipped == 0 || !csv.records.empty(), "residuals.csv",
          "every one of its " + std::to_string(skipped) +
              " rows has a non-finite m_hat, realized_hc or d_star (--skip-non-finite)");
  // Every row is checked before the first batch goes: a bad row stores nothing of the file.
  try {
    cal::validate_for_submit(csv);
  } catch (const InvalidArgument& e) {
    // Without the column every record has the option's value.
    if (e.field() == "vehicle" || e.field() == "city") {
      throw InvalidArgument("--" + e.field(), e.reason());
    }
    throw;
  }
  const std::vector<cal::ResidualRecord>& records = csv.records;
  cal::Client client = o.connection.connect();
  cal::SubmitResult total;
  for (std::size_t i = 0; i < records.size(); i += o.batch) {
    const std::size_t n = std::min(o.batch, records.size() - i);
    try {
      const cal::SubmitResult r = client.submit_residuals(std::span(records.data() + i, n));
      total.stored += r.stored;
      total.duplicates += r.duplicates;
    } catch (const cal::RpcError& e) {
      // Batches are all or nothing, and a repeated row is skipped as already stored. A call
      // that timed out or lost its server may still have stored its batch.
      const bool maybe_stored = e.code() == cal::StatusCode::kDeadlineExceeded ||
                                e.code() == cal::StatusCode::kUnavailable ||
                                e.code() == cal::StatusCode::kCancelled ||
                                e.code() == cal::StatusCode::kUnknown;
      const std::string from = "line " + std::to_string(csv.lines[i]);
      const std::string to = "line " + std::to_string(csv.lines[i + n - 1]);
      std::string what = i == 0 ? "" : "the rows before " + from + " were stored; ";
      what += maybe_stored ? "the rows from " + from + " to " + to +
                                 " may or may not have been stored, none after them"
                           : (i == 0 ? "nothing of the file was stored" : "none from it on");
      throw cal::RpcError(e.code(), e.message() + "; " + what +
                                        " (running submit again is safe: what is stored comes "
                                        "back as already stored)");
    }
  }
  std::cout << "submitted " << records.size() << " records: stored " << total.stored
            << ", already stored " << total.duplicates;
  if (skipped > 0) std::cout << ", skipped " << skipped << " with non-finite values";
  std::cout << "\n";
}

void freeze(const CalibOptions& o) {
  const cal::VersionInfo v = o.connection.connect().freeze_version(
      {o.fingerprint, o.statistic, o.etas, o.selection.get(), o.note});
  print_version(v);
}

void get(const CalibOptions& o) {
  cal::VersionRef ref = cal::Latest{};
  if (o.version > 0) ref = o.version;  // 0: not given (--version takes 1 and up)
  if (!o.alias.empty()) ref = cal::AliasName{o.alias};
  const cal::Calibration c =
      o.connection.connect().get_calibration(o.fingerprint, o.statistic, o.eta, ref);
  std::cout << "version " << c.version << "  statistic " << c.statistic << "  eta " << num(c.eta)
            << "  n " << c.n << "  k " << k_text(c.k) << "  q_hat " << num(c.q_hat) << "\n";
}

void versions(const CalibOptions& o) {
  const cal::VersionList list =
      o.connection.connect().list_versions(o.fingerprint, o.with_sessions);
  for (const cal::VersionInfo& v : list.versions) print_version(v);
  for (const auto& [name, version] : list.aliases) {
    std::cout << "alias " << name << " -> version " << version << "\n";
  }
}

void alias(const CalibOptions& o) {
  const std::optional<std::uint64_t> previous =
      o.connection.connect().set_alias(o.fingerprint, o.alias, o.version);
  std::cout << "alias " << o.alias << " -> version " << o.version << " (was "
            << (previous ? std::to_string(*previous) : "unset") << ")\n";
}

// What a stream's callbacks share with the command waiting on it. The end callback runs once,
// on the stream's thread; the item callback takes `m` too.
struct StreamEnd {
  std::mutex m;
  std::condition_variable cv;
  bool ended = false;
  cal::StatusCode code = cal::StatusCode::kOk;
  std::string message;

  std::function<void(cal::StatusCode, const std::string&)> callback() {
    return [this](cal::StatusCode c, const std::string& why) {
      std::lock_guard lock(m);
      ended = true;
      code = c;
      message = why;
      cv.notify_all();
    };
  }
  // Waits until the stream has ended or `done()` (read under `m`) holds; true if it ended.
  template <typename Done>
  bool wait(Done done) {
    std::unique_lock lock(m);
    cv.wait(lock, [&] { return ended || done(); });
    return ended;
  }
};

// One stream at a time; when the replica serving it goes away (the stream ends OK on a clean
// shutdown, UNAVAILABLE on a crash, CANCELLED when it was starting on a replica shutting
// down) a new one starts, which round_robin sends to a live replica.
// The new stream first repeats the alias's version, which is printed only if it changed. It
// gives up after kRetries streams in a row that ended without delivering anything or within
// a second, with a growing pause between them, so a fleet that is down is reported.
void watch(const CalibOptions& o) {
  constexpr int kRetries = 5;
  int seen = 0;
  std::uint64_t last = 0;  // the version printed last; versions start at 1
  cal::Client client = o.connection.connect();
  for (int failures = 0;;) {
    StreamEnd end;
    bool delivered = false;
    const auto started = std::chrono::steady_clock::now();
    auto stream = client.watch_calibration(
        o.fingerprint, o.alias,
        [&](const cal::VersionInfo& v) {
          std::lock_guard lock(end.m);
          delivered = true;
          if (v.version == last || (o.count > 0 && seen >= o.count)) return;
          print_version(v);
          std::cout.flush();
          last = v.version;
          ++seen;
          end.cv.notify_all();
        },
        end.callback());
    if (!end.wait([&] { return o.count > 0 && seen >= o.count; })) {
      stream->cancel();
      stream->wait();
      return;
    }
    stream->wait();  // its callbacks are done before the next stream's locals exist
    // We cancel only once --count is reached (returned above): a CANCELLED here is a replica
    // that shut down while the stream was starting.
    const bool replica_gone = end.code == cal::StatusCode::kOk ||
                              end.code == cal::StatusCode::kUnavailable ||
                              end.code == cal::StatusCode::kCancelled;
    if (delivered || std::chrono::steady_clock::now() - started > std::chrono::seconds(1)) {
      failures = 0;
    }
    if (!replica_gone || ++failures > kRetries) {
      if (end.code == cal::StatusCode::kOk) return;
      throw cal::RpcError(end.code, end.message);
    }
    std::cerr << "calib watch: stream ended (" << cal::status_code_name(end.code)
              << (end.message.empty() ? "" : ": " + end.message) << "); reconnecting\n";
    std::this_thread::sleep_for(std::chrono::milliseconds(100) * (1 << failures));
  }
}

void print_monitor(const cal::MonitorReport& r) {
  std::cout << "monitor  fingerprint " << r.fingerprint << "  alias " << r.alias << " -> version "
            << r.version << "  statistic " << r.statistic << "  calibration_units "
            << r.calibration_units << "\n";
  std::cout << "  sessions " << r.units << "  windows " << r.windows << "  rho " << num(r.rho)
            << "  (sessions begun after the version was frozen, outside its calibration set)\n";
  for (const cal::MonitorEtaReport& e : r.etas) {
    std::cout << "  eta " << num(e.eta) << "  q_hat " << num(e.q_hat) << "\n    ";
    print_proportion("coverage", e.coverage);
    std::cout << "    ";
    print_proportion("certificate_rate", e.certificate_rate);
    std::cout << "    ";
    print_proportion("unit_false_certification", e.false_certification);
  }
  std::cout << "  martingale " << num(r.martingale) << "  max " << num(r.max_martingale)
            << "  alarm at 1/delta = " << num(1 / r.delta) << "\n";
  if (r.alarm) {
    std::cout << "  ALARM: raised after session " << r.alarm_unit << " (" << r.alarm_session
              << ") at unix_ms " << r.alarm_at_unix_ms
              << ": the sessions are no longer exchangeable with the calibration's";
    if (r.canary_version > 0) {
      std::cout << "; candidate version " << r.canary_version << " is under alias canary";
    }
    std::cout << "\n";
  } else {
    std::cout << "  alarm: no\n";
  }
}

// Exits 3 with --fail-on-alarm when the alarm is raised, for scripts and cron.
void monitor(const CalibOptions& o) {
  cal::Client client = o.connection.connect();
  bool alarm = false;
  if (!o.follow) {
    const cal::MonitorReport r = client.get_monitor(o.fingerprint, o.alias);
    print_monitor(r);
    alarm = r.alarm;
  } else {
    StreamEnd end;
    int seen = 0;
    auto stream = client.watch_monitor(
        o.fingerprint, o.alias,
        [&](const cal::MonitorReport& r) {
          std::lock_guard lock(end.m);
          if (o.count > 0 && seen >= o.count) return;
          print_monitor(r);
          std::cout.flush();
          alarm = alarm || r.alarm;
          ++seen;
          end.cv.notify_all();
        },
        end.callback());
    const bool ended = end.wait([&] { return o.count > 0 && seen >= o.count; });
    stream->cancel();
    stream->wait();
    if (ended && end.code != cal::StatusCode::kOk) throw cal::RpcError(end.code, end.message);
  }
  if (alarm && o.fail_on_alarm) throw CLI::RuntimeError(3);
}

void evaluate(const CalibOptions& o) {
  const cal::HeldOutMetrics m = o.connection.connect().evaluate_version(
      {o.fingerprint, o.version, o.eta, o.rho, o.selection.get(), o.exclude_calibration});
  std::cout << "version " << o.version << "  eta " << num(o.eta) << "  q_hat " << num(m.q_hat)
            << "  rho " << num(o.rho) << "  units " << m.units << "  windows " << m.windows << "\n";
  print_proportion("coverage", m.coverage);
  print_proportion("certificate_rate", m.certificate_rate);
  print_proportion("unit_false_certification", m.false_certification);
}

}  // namespace

void add_calib_command(CLI::App& app) {
  auto o = std::make_shared<CalibOptions>();
  CLI::App* calib = app.add_subcommand("calib", "client of the calibration service (gRPC)");
  calib->require_subcommand(1);
  Connection& c = o->connection;
  calib
      ->add_option("--address", c.address,
                   "host:port of clearcert-calibration, or replicas host:port,host:port")
      ->envname("CLEARCERT_CALIBRATION_ADDRESS")
      ->capture_default_str();
  calib->add_option("--token", c.token, "bearer token")->envname("CLEARCERT_TOKEN");
  CLI::Option* ca = calib->add_option("--ca-cert", c.ca_file,
                                      "CA certificate (PEM) of the server's TLS certificate");
  calib->add_option("--tls-server-name", c.server_name, "name to check in the server certificate");
  calib->add_flag("--insecure", c.insecure, "plaintext, for a local development server only")
      ->excludes(ca);
  calib->add_option("--deadline-ms", c.deadline_ms, "per-call deadline")
      ->check(whole_number(1, std::numeric_limits<int>::max()))
      ->capture_default_str();

  // The service's INVALID_ARGUMENT ("field: reason") is invalid input like the CLI's own: exit 2.
  auto run = [o](void (*f)(const CalibOptions&)) {
    return [o, f] {
      try {
        f(*o);
      } catch (const cal::RpcError& e) {
        if (e.code() != cal::StatusCode::kInvalidArgument) throw;
        const std::size_t colon = e.message().find(": ");
        if (colon == std::string::npos) throw InvalidArgument("request", e.message());
        throw InvalidArgument(e.message().substr(0, colon), e.message().substr(colon + 2));
      }
    };
  };
  auto fingerprint = [o](CLI::App* s) {
    s->add_option("--fingerprint", o->fingerprint, "pipeline fingerprint")->required();
  };

  CLI::App* s =
      calib->add_subcommand("submit", "submit the residuals.csv that `clearcert replay` writes");
  s->add_option("csv", o->csv, "residuals.csv")->required();
  s->add_option("--vehicle", o->vehicle, "vehicle id when the file has no vehicle column")
      ->capture_default_str();
  s->add_option("--city", o->city, "city tag when the file has no city column");
  s->add_option("--batch", o->batch, "records per SubmitResiduals call")
      ->check(whole_number(1))
      ->capture_default_str();
  s->add_flag("--skip-non-finite", o->skip_non_finite,
              "drop rows with an infinite m_hat, realized_hc or d_star instead of failing");
  s->callback(run(submit));

  s = calib->add_subcommand("freeze", "freeze an immutable calibration version");
  fingerprint(s);
  s->add_option("--statistic", o->statistic, "e.g. nominal, cvar0.30")->required();
  s->add_option("--eta", o->etas, "miscoverage level(s), e.g. --eta 0.1 --eta 0.05")->required();
  s->add_option("--note", o->note, "free text stored with the version");
  o->selection.add_to(s);
  s->callback(run(freeze));

  s = calib->add_subcommand("get", "q_hat of a version, an alias or the latest version");
  fingerprint(s);
  s->add_option("--statistic", o->statistic)->required();
  s->add_option("--eta", o->eta)->required();
  CLI::Option* version = s->add_option("--version", o->version, "version number (default: latest)")
                             ->check(whole_number(1));
  s->add_option("--alias", o->alias, "alias, e.g. production")->excludes(version);
  s->callback(run(get));

  s = calib->add_subcommand("versions", "list the versions and aliases of a fingerprint");
  fingerprint(s);
  s->add_flag("--sessions", o->with_sessions, "also print each version's session set");
  s->callback(run(versions));

  s = calib->add_subcommand("alias", "point an alias at a version (rollback: point it back)");
  fingerprint(s);
  s->add_option("name", o->alias, "alias, e.g. production or canary")->required();
  s->add_option("version", o->version, "version number")->required()->check(whole_number(1));
  s->callback(run(alias));

  s = calib->add_subcommand("watch", "print the alias's version now and at every change");
  fingerprint(s);
  s->add_option("--alias", o->alias, "alias to follow (\"latest\": every new version)")->required();
  s->add_option("--count", o->count, "exit after this many versions (default: run until killed)")
      ->check(whole_number(1, std::numeric_limits<int>::max()));
  s->callback(run(watch));

  s = calib->add_subcommand("monitor",
                            "coverage of the alias's version on the sessions after its freeze, "
                            "and the drift alarm");
  fingerprint(s);
  s->add_option("--alias", o->alias, "a monitored alias, e.g. production")->required();
  s->add_flag("--watch", o->follow, "print the report again at every change");
  s->add_option("--count", o->count, "with --watch: exit after this many reports")
      ->check(whole_number(1, std::numeric_limits<int>::max()));
  s->add_flag("--fail-on-alarm", o->fail_on_alarm, "exit with status 3 when the alarm is raised");
  s->callback(run(monitor));

  s = calib->add_subcommand("evaluate",
                            "held-out coverage, certificate rate and unit FC of a version");
  fingerprint(s);
  s->add_option("--version", o->version)->required()->check(whole_number(1));
  s->add_option("--eta", o->eta)->required();
  s->add_option("--rho", o->rho, "certification margin")->capture_default_str();
  s->add_flag("--exclude-calibration", o->exclude_calibration,
              "drop selected sessions that are in the version's calibration set");
  o->selection.add_to(s);
  s->callback(run(evaluate));
}

}  // namespace clearcert::cli
