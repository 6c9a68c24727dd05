// clearcert-calibration: the calibration service (docs/calibration-service.md).
//   clearcert-calibration --config deploy/calibration.yaml [--insecure] [--port-file PATH]
//   clearcert-calibration --config ... --backup DEST   (online backup of the live database)
//   clearcert-calibration --config ... --migrate-from OLD.db   (SQLite store -> the configured
//                                                                PostgreSQL database)
// SIGTERM / SIGINT shut it down cleanly: streams end, in-flight calls finish, the store closes.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <fstream>
#include <iostream>
#include <optional>
#include <utility>

#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/migrate_store.hpp"
#include "clearcert/calibration/open_store.hpp"
#include "clearcert/calibration/server.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/config/command_line.hpp"
#include "clearcert/error.hpp"

int main(int argc, char** argv) {
  using namespace clearcert::calibration;
  CLI::App app{
      "clearcert-calibration: residuals in SQLite or PostgreSQL, versioned q-hat over gRPC"};
  std::string config_path;
  bool insecure = false;
  std::string port_file;
  std::string backup;
  std::string migrate_from;
  app.add_option("--config", config_path, "YAML configuration")->required();
  app.add_flag("--insecure", insecure, "plaintext gRPC, for local development only");
  app.add_option("--port-file", port_file, "write the bound port to this file once listening");
  std::string metrics_port_file;
  app.add_option("--metrics-port-file", metrics_port_file,
                 "write the bound port of metrics_listen to this file once listening");
  auto* backup_option =
      app.add_option("--backup", backup, "copy the database to this file (online backup) and exit");
  app.add_option("--migrate-from", migrate_from,
                 "copy this SQLite store into the configured PostgreSQL database and exit")
      ->excludes(backup_option);
  if (const std::optional<int> exit_code =
          clearcert::config::parse_command_line(app, argc, argv, "clearcert-calibration")) {
    return *exit_code;
  }

  // Block the shutdown signals in every thread (gRPC's included); main waits for them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  try {
    ServerConfig config = load_config(config_path);
    if (insecure) config.insecure = true;
    spdlog::set_level(spdlog::level::from_str(config.log_level));
    if (!backup.empty()) {
      if (is_postgres_uri(config.database.string())) {
        throw clearcert::InvalidArgument(
            "--backup",
            "is for a SQLite database; back a PostgreSQL one up with its own tools "
            "(pg_dump, base backups)");
      }
      backup_sqlite_database(config.database, backup);
      spdlog::info("backed up {} to {}", config.database.string(), backup);
      return 0;
    }
    if (!migrate_from.empty()) {
      StoreOptions options;
      options.password_file = config.database_password_file.string();
      const MigrationReport report =
          migrate_sqlite_to_postgres(migrate_from, config.database.string(), options);
      std::string text = describe(report);
      std::cout << text << std::flush;
      text.pop_back();
      std::replace(text.begin(), text.end(), '\n', ',');
      spdlog::info("migrated {} into {}: {}", migrate_from,
                   describe_database(config.database.string()), text);
      return 0;
    }
    if (!port_file.empty() && config.listen.starts_with("unix:")) {
      throw clearcert::InvalidArgument(
          "--port-file", "listen is a unix socket (" + config.listen + "): it has no port");
    }
    if (!metrics_port_file.empty() && config.metrics_listen.empty()) {
      throw clearcert::InvalidArgument("--metrics-port-file", "metrics_listen is not set");
    }
    // Each port is written to PATH.tmp, then renamed, so a reader never sees a partial number.
    // PATH.tmp is tried before the server starts: a file that cannot be written is an error
    // with nothing served.
    const auto temporary = [](const std::string& path, const char* option) {
      std::ofstream out(path + ".tmp", std::ios::trunc);
      if (!out) throw clearcert::InvalidArgument(option, "cannot write " + path + ".tmp");
      return out;
    };
    for (const auto& [path, option] : {std::pair{metrics_port_file, "--metrics-port-file"},
                                       std::pair{port_file, "--port-file"}}) {
      if (path.empty()) continue;
      temporary(path, option).close();
      std::filesystem::remove(path + ".tmp");
    }
    CalibrationServer server(config);
    const auto write_port = [&](const std::string& path, const char* option, int port) {
      if (path.empty()) return;
      temporary(path, option) << port << "\n";
      std::filesystem::rename(path + ".tmp", path);
    };
    // The metrics port first, so a reader that waits for --port-file finds both.
    write_port(metrics_port_file, "--metrics-port-file", server.metrics_port());
    write_port(port_file, "--port-file", server.port());
    int signal = 0;
    sigwait(&signals, &signal);
    spdlog::info("signal {}: shutting down", signal);
    server.shutdown();
  } catch (const clearcert::InvalidArgument& e) {
    // Options are named by their flag (--port-file), settings by their key.
    spdlog::error("invalid {}: {}", e.field().starts_with("--") ? "argument" : "configuration",
                  e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
