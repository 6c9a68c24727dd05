// `clearcert closed-loop`: the paper's closed-loop integration diagnostic and the closed-loop
// certificate (docs/closed-loop.md). A thin adapter: the options become a ClosedLoopConfig, the
// library rolls out both policies and writes the outputs, and the two tables go to stdout.
#include <chrono>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>

#include "clearcert/replay/closed_loop.hpp"
#include "clearcert/replay/closed_loop_report.hpp"
#include "clearcert/replay/progress.hpp"
#include "clearcert/replay/report.hpp"
#include "commands.hpp"
#include "options.hpp"

namespace clearcert::cli {
namespace {

struct ClosedLoopOptions {
  std::string data;
  std::string out = "closed-loop-out";
  std::string config;
  std::uint64_t seed = 1;
  std::size_t threads = 2;
  double rollout = 0;
  double replan = 0;
  std::string tracking;
  bool quiet = false;
};

// "94.7": one decimal, as the report's shares.
std::string percent(double share) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << share * 100.0;
  return o.str();
}

void run(const ClosedLoopOptions& o, CLI::App& cmd) {
  check_data_dir(o.data);
  replay::ClosedLoopConfig config;
  config.replay.threads = o.threads;  // the CLI's default (2), unless the config file sets it
  if (!o.config.empty()) config = replay::load_closed_loop_config(o.config, config);
  // Command-line options override the config file only where given.
  if (cmd.count("--seed")) config.replay.seed = o.seed;
  if (cmd.count("--threads")) config.replay.threads = o.threads;
  if (cmd.count("--rollout-seconds")) config.rollout_seconds = o.rollout;
  if (cmd.count("--replan-seconds")) config.replan_seconds = o.replan;
  if (cmd.count("--tracking")) config.tracking = *replay::parse_tracking_model(o.tracking);
  naming_options(cmd,
                 {{"closed_loop.rollout_seconds", "--rollout-seconds"},
                  {"closed_loop.replan_seconds", "--replan-seconds"}},
                 [&] { replay::validate(config); });
  replay::check_output_dir(o.out, o.data);

  const auto start = std::chrono::steady_clock::now();
  replay::ClosedLoopResult result;
  {
    replay::ProgressBar bar("closed-loop", !o.quiet);
    loading_recordings(o.data, [&] {
      result = replay::run_closed_loop(
          o.data, config, [&](std::size_t done, std::size_t total) { bar.update(done, total); });
    });
  }
  replay::write_closed_loop_outputs(result, config, o.out);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::cout << "Closed loop on " << result.data.describe() << " — " << result.sessions.size()
            << " sessions, " << result.windows << " replanning windows; native kept in "
            << result.retained.successes << " (" << percent(result.retained.value) << " %), "
            << result.sessions_without_override << " sessions without override\n\n"
            << replay::format_closed_loop_table(result) << "\nClosed-loop certificate — "
            << result.split.calibration.size() << " calibration / " << result.split.test.size()
            << " test sessions\n\n"
            << replay::format_table_one(result.certificate);
  if (result.skipped_tracks) {
    // Said even with --quiet: the rollouts ran on less data than the directory holds.
    std::cerr << "closed-loop: skipped " << result.skipped_tracks << " malformed tracks ("
              << result.skipped_rows << " rows)\n";
  }
  if (!o.quiet) {
    std::cerr << "closed-loop: " << threads_name(result.threads) << "; wrote " << o.out
              << "/{results.json,report.md,windows.csv,case-*.svg} in " << seconds << " s\n";
  }
}

}  // namespace

void add_closed_loop_command(CLI::App& app) {
  auto options = std::make_shared<ClosedLoopOptions>();
  CLI::App* cmd = app.add_subcommand(
      "closed-loop",
      "Drive the ego of every session in closed loop under the native planner and under the "
      "clearance intervention rule (other agents replay their logs): the paper's closed-loop "
      "diagnostic with paired bootstrap intervals, and a conformal certificate calibrated on the "
      "frozen rollout policy; writes results.json, report.md, windows.csv and case figures");
  cmd->add_option("--data", options->data,
                  "Directory of track files (recorded traffic or a `clearcert simulate` world), "
                  "searched recursively")
      ->required();
  cmd->add_option("--out", options->out, "Output directory (created if missing)")
      ->capture_default_str();
  cmd->add_option("--seed", options->seed,
                  "Seed of the calibration/test split and of the bootstrap resamples")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--config", options->config,
                  "JSON file overriding study settings: the replay's keys plus a \"closed_loop\" "
                  "object (docs/closed-loop.md); command-line options win over it")
      ->check(CLI::ExistingFile);
  cmd->add_option("--threads", options->threads,
                  "Worker threads (sessions in parallel; 0 = all cores). Results do not depend on "
                  "it")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--rollout-seconds", options->rollout,
                  "Rollout length per session in seconds (default 15; changes the fingerprint)");
  cmd->add_option("--replan-seconds", options->replan,
                  "Replanning period in seconds, a multiple of 0.1 (default 0.1; changes the "
                  "fingerprint)");
  cmd->add_option("--tracking", options->tracking,
                  "How the ego executes its plan: kinematic_bicycle (default) or exact")
      ->check(CLI::IsMember({"exact", "kinematic_bicycle"}));
  cmd->add_flag("--quiet", options->quiet, "No progress bar or summary on stderr");
  cmd->callback([options, cmd] { run(*options, *cmd); });
}

}  // namespace clearcert::cli
