// `clearcert replay`: the paper's study on recorded INTERACTION traffic. A thin adapter: the
// options become a ReplayConfig, the library runs the study and writes the outputs, and
// Table I goes to stdout.
#include <chrono>
#include <iostream>
#include <string>

#include "clearcert/replay/config.hpp"
#include "clearcert/replay/map_pipeline.hpp"
#include "clearcert/replay/progress.hpp"
#include "clearcert/replay/report.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/study.hpp"
#include "clearcert/replay/tracks.hpp"
#include "commands.hpp"
#include "options.hpp"

namespace clearcert::cli {
namespace {

struct ReplayOptions {
  std::string data;
  std::string out = "replay-out";
  std::string config;
  std::string sessions = "fixed";
  std::string maps;
  std::uint64_t seed = 1;
  std::size_t threads = 2;
  std::size_t samples = 0;
  std::size_t splits = 0;
  double rho = -1;
  bool quiet = false;
  bool every_second = false;
  bool skip_bad_tracks = false;
  bool no_maps = false;
};

void run(const ReplayOptions& o, CLI::App& cmd) {
  check_data_dir(o.data);
  replay::ReplayConfig config;
  // Maps found → the map-aware planner, unless the config file or a flag says otherwise.
  config.scenario.maps.mode = replay::MapMode::kAuto;
  config.threads = o.threads;  // the CLI's default (2), unless the config file sets it
  if (!o.config.empty()) config = replay::load_config(o.config, config);
  // Command-line options override the config file only where given.
  if (cmd.count("--seed")) config.seed = o.seed;
  if (cmd.count("--threads")) config.threads = o.threads;
  if (cmd.count("--samples")) config.scenario.predictor.samples = o.samples;
  if (cmd.count("--splits")) config.repeated_splits = o.splits;
  if (cmd.count("--rho")) config.rho = o.rho;
  if (cmd.count("--sessions")) {
    // CLI11 has already checked the name, so the parse cannot fail here.
    config.scenario.sessions.mode = *replay::parse_session_mode(o.sessions);
  }
  if (o.every_second) config.scenario.sessions.every_second = true;
  if (o.skip_bad_tracks) config.skip_bad_tracks = true;
  // --no-maps → the map-less planner; --maps DIR → maps there for every site.
  if (o.no_maps) config.scenario.maps.mode = replay::MapMode::kOff;
  if (!o.maps.empty()) {
    config.scenario.maps.mode = replay::MapMode::kOn;
    config.scenario.maps.dir = o.maps;
  }
  naming_options(cmd,
                 {{"repeated_splits", "--splits"},
                  {"scenario.predictor.samples", "--samples"},
                  {"rho", "--rho"}},
                 [&] { replay::validate(config); });
  replay::check_output_dir(o.out, o.data);
  config = replay::resolve_maps(config, o.data);

  const auto start = std::chrono::steady_clock::now();
  replay::StudyResult result;
  {
    replay::ProgressBar bar("replay", !o.quiet);
    loading_recordings(o.data, [&] {
      result = replay::run_study(
          o.data, config, [&](std::size_t done, std::size_t total) { bar.update(done, total); });
    });
  }
  replay::write_outputs(result, config, o.out);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::cout << "Table I on " << result.data.describe() << " — " << result.split.calibration.size() << " calibration / "
            << result.split.test.size() << " test sessions (" << result.windows << " windows from "
            << result.recordings << " recordings), rho = " << config.rho << "\n\n"
            << replay::format_table_one(result.table);
  if (result.skipped_tracks) {
    // Said even with --quiet: the study ran on less data than the directory holds.
    std::cerr << "replay: skipped " << result.skipped_tracks << " malformed tracks ("
              << result.skipped_rows << " rows)\n";
  }
  if (!o.quiet) {
    std::cerr << "replay: " << result.sessions_eligible << " eligible of " << result.sessions_total
              << " sessions, maps " << replay::map_mode_name(result.maps) << ", "
              << threads_name(result.threads);
    std::cerr << "; wrote " << o.out << "/{results.json,report.md,residuals.csv,coverage.svg} in "
              << seconds << " s\n";
  }
}

}  // namespace

void add_replay_command(CLI::App& app) {
  auto options = std::make_shared<ReplayOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Run the paper's certification study on recorded or simulated traffic: sessions, planning "
      "queries, selection, realized clearance, split-conformal calibration; writes results.json, "
      "report.md, residuals.csv and coverage.svg and prints Table I");
  cmd->add_option("--data", options->data,
                  "Directory of track files in the INTERACTION format (*.csv, *.csv.gz; recorded "
                  "traffic, or a world from `clearcert simulate`), searched recursively; one file "
                  "is one recording, its parent directory the site")
      ->required();
  cmd->add_option("--out", options->out, "Output directory (created if missing)")
      ->capture_default_str();
  cmd->add_option("--seed", options->seed,
                  "Seed of the session-disjoint 50/50 calibration/test split (the repeated "
                  "splits derive their seeds from it)")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--config", options->config,
                  "JSON file overriding study settings (see docs/replay.md); command-line options "
                  "win over it")
      ->check(CLI::ExistingFile);
  cmd->add_option("--threads", options->threads,
                  "Worker threads (recordings in parallel; 0 = all cores). Results do not depend "
                  "on it")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--samples", options->samples,
                  "Sampled joint futures per query N (default 64, at most 4096; changes the "
                  "fingerprint)")
      ->check(whole_number());
  cmd->add_option("--splits", options->splits,
                  "Number of random splits for the validity table (default 200, at most 10000)")
      ->check(whole_number());
  cmd->add_option("--rho", options->rho,
                  "Requested clearance buffer rho >= 0 in metres (default 0)");
  cmd->add_option("--sessions", options->sessions,
                  "Session mode: fixed (complete 30 s segments of each recording) or "
                  "per-recording (each recording is one session, for datasets of short scenes; "
                  "changes the fingerprint)")
      ->check(CLI::IsMember({"fixed", "per-recording"}))
      ->capture_default_str();
  cmd->add_flag("--windows-every-second", options->every_second,
                "One planning window every 1 s of each session instead of one per session; "
                "each session is scored by the maximum over its windows");
  cmd->add_flag("--skip-bad-tracks", options->skip_bad_tracks,
                "Drop malformed tracks (and report how many) instead of stopping at the first "
                "bad row");
  auto* maps =
      cmd->add_option("--maps", options->maps,
                      "Directory of the sites' maps, Lanelet2 <SITE>.osm or SUMO <SITE>.net.xml "
                      "(default: <data>/maps/ or the dataset's maps/ beside recorded_trackfiles/); "
                      "with maps the planner follows lanelet routes at the speed limit")
          ->check(CLI::ExistingDirectory);
  cmd->add_flag("--no-maps", options->no_maps,
                "The map-less planner (the ego's logged path and fastest logged speed) even "
                "where maps are found")
      ->excludes(maps);
  cmd->add_flag("--quiet", options->quiet, "No progress bar or summary on stderr");
  cmd->callback([options, cmd] { run(*options, *cmd); });
}

}  // namespace clearcert::cli
