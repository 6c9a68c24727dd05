// The command line of the service binaries (clearcert-calibration, clearcert-evaluator, the
// example planner): a CLI11 parse error exits 2 with the program's own message, as every other
// invalid argument does, instead of CLI11's codes (104–109).
#pragma once

#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>
#include <string>

namespace clearcert::config {

// The exit code when the program must stop now (--help: 0; a parse error: 2), else nullopt.
inline std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv,
                                             const std::string& program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << program << ": invalid argument: " << e.what() << " (see --help)\n";
    return 2;
  }
  return std::nullopt;
}

}  // namespace clearcert::config
