#include <iostream>
#include <string>
#include <string_view>

#include "clearcert/error.hpp"
#include "commands.hpp"

namespace {

// "replay, closed-loop, simulate, calib": what `clearcert bogus` is told to use instead.
std::string subcommand_names(CLI::App& app) {
  std::string out;
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    out += (out.empty() ? "" : ", ") + sub->get_name();
  }
  return out;
}

bool is_subcommand(CLI::App& app, std::string_view name) {
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == name) return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"clearcert: calibrated safety-clearance certificates for selected trajectories"};
  app.require_subcommand(1);
  clearcert::cli::add_replay_command(app);
  clearcert::cli::add_closed_loop_command(app);
  clearcert::cli::add_simulate_command(app);
  clearcert::cli::add_calib_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --version: CLI11's own output, exit 0
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a command's own exit code (calib --fail-on-alarm: 3)
  } catch (const CLI::ParseError& e) {
    // A usage error is invalid input (docs/error-model.md): exit 2, not CLI11's own codes.
    if (argc > 1 && argv[1][0] != '-' && !is_subcommand(app, argv[1])) {
      std::cerr << "clearcert: unknown subcommand '" << argv[1]
                << "' (subcommands: " << subcommand_names(app) << ")\n";
    } else {
      std::cerr << "clearcert: " << e.what() << "\nRun with --help for more information.\n";
    }
    return 2;
  } catch (const clearcert::InvalidArgument& e) {
    std::cerr << "clearcert: invalid argument: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "clearcert: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
