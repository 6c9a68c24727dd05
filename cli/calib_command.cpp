// Placeholder until the calib subcommand lands; replaced by its real implementation.
#include "commands.hpp"

namespace clearcert::cli {

void add_calib_command(CLI::App& app) {
  app.add_subcommand("calib", "(not built yet)")->callback([] { throw CLI::RuntimeError(2); });
}

}  // namespace clearcert::cli
