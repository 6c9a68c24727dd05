// `clearcert simulate`: the built-in traffic world. SUMO simulates each shipped site and the
// library writes recordings in the INTERACTION track format, which `clearcert replay`, the
// replay planner and the demo read as they read recorded traffic.
#include <chrono>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "clearcert/replay/progress.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/sumo/world.hpp"
#include "commands.hpp"
#include "options.hpp"

namespace clearcert::cli {
namespace {

struct SimulateOptions {
  sumo::WorldOptions world;
  std::string sites_dir;
  bool quiet = false;
};

void run(SimulateOptions& o, const CLI::App& cmd) {
  o.world.sites_root = o.sites_dir;
  const auto start = std::chrono::steady_clock::now();
  sumo::WorldSummary summary;
  {
    replay::ProgressBar bar("simulate", !o.quiet);
    // The library names WorldOptions' fields; the user typed the flags.
    naming_options(cmd,
                   {{"out", "--out"},
                    {"minutes", "--minutes"},
                    {"recording_minutes", "--recording-minutes"},
                    {"sites", "--sites"},
                    {"sites_root", "--sites-dir"}},
                   [&] {
                     summary = sumo::generate_world(
                         o.world,
                         [&](std::size_t done, std::size_t total) { bar.update(done, total); });
                   });
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "SUMO world (simulated traffic): SUMO " << summary.sumo_version << ", seed "
            << o.world.seed << ", " << o.world.minutes << " min per site -> "
            << o.world.out.string() << (summary.reused ? " (up to date, reused)" : "") << "\n";
  std::cout << "| site | kind | recordings | vehicles | removed (teleported) | rows |\n"
               "|---|---|---|---|---|---|\n";
  for (const auto& s : summary.sites) {
    std::cout << "| " << s.name << " | " << s.kind << " | " << s.recordings << " | " << s.vehicles
              << " | " << s.removed << " | " << s.rows << " |\n";
  }
  // Sessions are complete 30 s segments of one recording: a shorter world gives the replay
  // nothing to certify. Allowed (a world of a few seconds is quick to look at), but said.
  const double session_seconds = replay::SessionConfig{}.session_seconds;
  if (std::isfinite(o.world.minutes) && o.world.minutes > 0 &&
      o.world.minutes * 60.0 < session_seconds) {
    std::cerr << "clearcert: warning: --minutes " << o.world.minutes << " records "
              << o.world.minutes * 60.0 << " s per site, less than one " << session_seconds
              << " s session: `clearcert replay` and `closed-loop` will find no session in "
                 "this world\n";
  }
  if (!o.quiet) std::cerr << "simulate: done in " << seconds << " s\n";
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Generate simulated traffic with SUMO (signalised intersection, roundabout, highway "
      "merge) as recordings in the INTERACTION track format that `clearcert replay` reads; "
      "writes DIR/<SITE>/vehicle_tracks_NNN.csv.gz, DIR/maps/<SITE>.net.xml, DIR/world.json");
  cmd->add_option(
         "--out", options->world.out,
         "Output directory; a world there is replaced as a whole (refused when it holds files "
         "that are not the world's, unless --force)")
      ->required();
  cmd->add_option("--seed", options->world.seed,
                  "Seed of every SUMO run (the same seed and "
                  "inputs give byte-identical recordings)")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--minutes", options->world.minutes,
                  "Recorded minutes per site (after SUMO's warm-up)")
      ->capture_default_str();
  cmd->add_option("--recording-minutes", options->world.recording_minutes,
                  "Longest recording; a site's minutes are cut into recordings of this length")
      ->capture_default_str();
  cmd->add_option("--sites", options->world.sites,
                  "Sites to simulate (default: all shipped sites), comma-separated")
      ->delimiter(',');
  cmd->add_option("--sites-dir", options->sites_dir,
                  "Directory of site inputs (default: the shipped sumo/sites)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--threads", options->world.threads,
                  "SUMO runs in parallel (0 = all cores); the output does not depend on it")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_flag("--force", options->world.force,
                "Regenerate even when DIR already holds the world of these inputs, and replace DIR "
                "even when it holds files that are not the world's (they are deleted)");
  cmd->add_flag("--quiet", options->quiet, "No progress bar or timing on stderr");
  cmd->callback([options, cmd] { run(*options, *cmd); });
}

}  // namespace clearcert::cli
