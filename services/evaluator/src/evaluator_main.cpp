// clearcert-evaluator --config deploy/evaluator.yaml: the on-vehicle certification service.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "clearcert/config/command_line.hpp"
#include "clearcert/error.hpp"
#include "clearcert/evaluator/config.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/service.hpp"
#include "clearcert/fingerprint.hpp"

namespace {
volatile std::sig_atomic_t g_signals = 0;  // SIGINT and SIGTERM received
volatile std::sig_atomic_t g_last_signal = 0;
volatile std::sig_atomic_t g_intake_stopped = 0;  // every outcome received is in the spool

constexpr char kForcedExit[] =
    "clearcert-evaluator: second signal: exiting now; unshipped residuals stay in the spool and "
    "are shipped at the next start\n";

// A second signal ends a slow shutdown (a shipment to a hung calibration service waits out
// its deadline) at once — but only once every outcome received is in the spool, which is
// durable and marks a row shipped only after the service acknowledged it. Until then the
// exit waits for the spool (main, below).
void on_signal(int signal) {
  g_signals = g_signals + 1;
  g_last_signal = signal;
  if (g_signals > 1 && g_intake_stopped) {
    (void)!write(STDERR_FILENO, kForcedExit, sizeof kForcedExit - 1);
    _exit(128 + signal);
  }
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"clearcert-evaluator: certifies planning queries over DDS and ships residuals"};
  std::string config_path = "deploy/evaluator.yaml";
  int domain_id = 0;
  std::string print_for;
  std::string metrics_port_file;
  app.add_option("--config", config_path, "YAML configuration (deploy/evaluator.yaml)");
  app.add_option("--domain-id", domain_id, "DDS domain id, overrides dds.domain_id");
  app.add_option("--print-fingerprints", print_for,
                 "print 'statistic fingerprint' of each pipeline this configuration runs for the "
                 "planner identity PLANNER_FINGERPRINT, and exit")
      ->type_name("PLANNER_FINGERPRINT");
  app.add_option("--metrics-port-file", metrics_port_file,
                 "write the bound port of metrics_listen to this file before printing 'ready'");
  if (const auto stop =
          clearcert::config::parse_command_line(app, argc, argv, "clearcert-evaluator")) {
    return *stop;
  }

  try {
    // Printing fingerprints reads only the pipeline: a copy of the configuration does without
    // the files a running evaluator opens.
    clearcert::evaluator::EvaluatorConfig config = clearcert::evaluator::load_config(
        config_path, print_for.empty() ? clearcert::evaluator::Files::kChecked
                                       : clearcert::evaluator::Files::kUnchecked);
    if (app.count("--domain-id") > 0) {
      clearcert::evaluator::validate_domain_id(domain_id, "--domain-id");
      config.dds.domain_id = domain_id;
    }
    if (!metrics_port_file.empty() && config.metrics_listen.empty()) {
      throw clearcert::InvalidArgument("--metrics-port-file", "metrics_listen is not set");
    }
    if (!metrics_port_file.empty()) {  // tried before anything starts
      const std::string tmp = metrics_port_file + ".tmp";
      if (!std::ofstream(tmp)) {
        throw clearcert::InvalidArgument("--metrics-port-file", "cannot write " + tmp);
      }
      std::filesystem::remove(tmp);
    }
    if (!print_for.empty()) {
      clearcert::validate_fingerprint(print_for, "--print-fingerprints");
      for (const auto& p : clearcert::evaluator::make_pipelines(print_for, config.pipeline)) {
        std::cout << p.statistic_name << " " << p.fingerprint << "\n";
      }
      return 0;
    }
    spdlog::set_level(spdlog::level::from_str(config.log_level));
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    clearcert::evaluator::EvaluatorService service(config);
    spdlog::info(
        "evaluator: serving on DDS domain {} ({} statistics per planner identity); spool {}",
        config.dds.domain_id, config.pipeline.statistics.size(), config.spool.path.string());
    if (!metrics_port_file.empty()) {
      // Written then renamed, so a reader never sees a partial number.
      const std::string tmp = metrics_port_file + ".tmp";
      std::ofstream(tmp) << service.metrics_port() << "\n";
      std::filesystem::rename(tmp, metrics_port_file);
    }
    std::cout << "ready" << std::endl;  // for scripts and tests that start us
    while (g_signals == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    service.stop_intake();
    g_intake_stopped = 1;
    if (g_signals > 1) {  // the second came while the last outcomes were being spooled
      std::cerr << kForcedExit;
      std::_Exit(128 + g_last_signal);
    }
    const auto s = service.stats();
    spdlog::info(
        "evaluator: stopping; queries {} (invalid {}), certificates {} (certified {}), outcomes {} "
        "(unmatched {}), residuals spooled {} shipped {} (failed shipments {}), pending expired "
        "{} evicted {}",
        s.queries, s.invalid_queries, s.certificates, s.certified, s.outcomes, s.unmatched_outcomes,
        s.residuals_spooled, s.residuals_shipped, s.ship_failures, s.pending_expired,
        s.pending_evicted);
  } catch (const clearcert::InvalidArgument& e) {
    // Options are named by their flag (--print-fingerprints), settings by config.<key>.
    const bool option = e.field().rfind("--", 0) == 0;
    std::cerr << "clearcert-evaluator: "
              << (option ? "invalid argument: " : "invalid configuration: ") << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "clearcert-evaluator: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
