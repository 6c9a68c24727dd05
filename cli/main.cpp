#include <iostream>
#include <optional>
#include <string>
#include <utility>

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

// The first word of the command line that stands where a subcommand must (`bogus` in
// `clearcert bogus`, `sumbit` in `clearcert calib --insecure sumbit`) and names none, with the
// command it was given to; nullopt when there is none.
std::optional<std::pair<std::string, CLI::App*>> unknown_subcommand(CLI::App& app, int argc,
                                                                    char** argv) {
  CLI::App* at = &app;
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.starts_with("-")) {
      // An option that takes a value takes the next word too (`--address 127.0.0.1:50051`).
      const CLI::Option* option = at->get_option_no_throw(word.substr(0, word.find('=')));
      if (option && option->get_items_expected_max() > 0 && word.find('=') == std::string::npos)
        ++i;
      continue;
    }
    if (at->get_require_subcommand_min() == 0) return std::nullopt;  // a positional argument
    const auto subs = at->get_subcommands([&](CLI::App* sub) { return sub->get_name() == word; });
    if (subs.empty()) return std::pair{word, at};
    at = subs.front();
  }
  return std::nullopt;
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
    return app.exit(e);  // --help: CLI11's own output, exit 0
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a command's own exit code (calib --fail-on-alarm: 3)
  } catch (const CLI::ParseError& e) {
    // A usage error is invalid input (docs/error-model.md): exit 2, not CLI11's own codes.
    if (const auto unknown = unknown_subcommand(app, argc, argv)) {
      const CLI::App* parent = unknown->second;
      std::cerr << "clearcert: unknown subcommand '" << unknown->first << "'"
                << (parent == &app ? "" : " of " + parent->get_name())
                << " (subcommands: " << subcommand_names(*unknown->second) << ")\n";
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
