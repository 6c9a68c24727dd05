// Running the real `clearcert` binary from a test: its exit code and everything it printed.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace clearcert::replay::testing {

struct CliRun {
  int status = -1;     // exit code
  std::string output;  // stdout and stderr
};

// `clearcert ARGS` (ARGS as a shell would split them), stderr merged into the output, after the
// shell commands `before` ("cd DIR && ", "ulimit -v KB && ").
inline CliRun run_clearcert(const std::string& args, const std::string& before = "") {
  const std::string command = before + CLEARCERT_CLI_BINARY + " " + args + " 2>&1";
  CliRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  char buffer[4096];
  std::size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

}  // namespace clearcert::replay::testing
