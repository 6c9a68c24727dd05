#include <iostream>

#include "clearcert/error.hpp"
#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"clearcert: calibrated safety-clearance certificates for selected trajectories"};
  app.require_subcommand(1);
  clearcert::cli::add_replay_command(app);
  clearcert::cli::add_closed_loop_command(app);
  clearcert::cli::add_simulate_command(app);
  clearcert::cli::add_calib_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const clearcert::InvalidArgument& e) {
    std::cerr << "clearcert: invalid argument: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "clearcert: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
