// The real clearcert-calibration binary as a child process, for tests that kill it: spawned
// with --config and --port-file, port() waits until it listens, stop(signal) signals and reaps
// it. The destructor kills what still runs (SIGKILL). Also free_port(), a loopback port that was
// free a moment ago, for replicas that must come back on the port their clients know.
#pragma once

#include <sys/types.h>

#include <filesystem>

namespace clearcert::calibration::testing {

class ServerProcess {
 public:
  ServerProcess(const std::filesystem::path& binary, const std::filesystem::path& config,
                const std::filesystem::path& port_file);
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Waits (up to 5 s) for the port file, which the server writes once it listens.
  int port();
  // Sends `signal`, reaps the process and returns its wait status.
  int stop(int signal);
  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

 private:
  std::filesystem::path port_file_;
  pid_t pid_ = -1;
};

// Binds 127.0.0.1:0, reads the port the kernel chose and closes the socket.
int free_port();

}  // namespace clearcert::calibration::testing
