// Placeholder until the replay subcommand lands; replaced by its real implementation.
#include "commands.hpp"

namespace clearcert::cli {

void add_replay_command(CLI::App& app) {
  app.add_subcommand("replay", "(not built yet)")->callback([] { throw CLI::RuntimeError(2); });
}

}  // namespace clearcert::cli
