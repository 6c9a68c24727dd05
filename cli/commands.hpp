// Subcommands of the `clearcert` CLI. Each add_* registers one subcommand (and its options)
// on the app; its callback runs the command and throws CLI::RuntimeError(code) on failure.
#pragma once

#include <CLI/CLI.hpp>

namespace clearcert::cli {

void add_replay_command(CLI::App& app);       // clearcert replay
void add_closed_loop_command(CLI::App& app);  // clearcert closed-loop
void add_simulate_command(CLI::App& app);  // clearcert simulate
void add_calib_command(CLI::App& app);   // clearcert calib submit|freeze|get|...

}  // namespace clearcert::cli
