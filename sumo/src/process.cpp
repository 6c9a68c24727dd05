#include "clearcert/sumo/process.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

extern char** environ;

namespace clearcert::sumo {
namespace {

// Closes a descriptor on scope exit.
struct Fd {
  int fd = -1;
  ~Fd() { reset(); }
  void reset() {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
};

struct SpawnActions {
  posix_spawn_file_actions_t actions;
  SpawnActions() { posix_spawn_file_actions_init(&actions); }
  ~SpawnActions() { posix_spawn_file_actions_destroy(&actions); }
};

}  // namespace

std::optional<std::filesystem::path> find_program(const std::string& program) {
  if (program.find('/') != std::string::npos) {
    if (::access(program.c_str(), X_OK) == 0) return std::filesystem::path(program);
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::string_view dirs = path ? path : "/usr/bin:/bin";
  while (!dirs.empty()) {
    const auto colon = dirs.find(':');
    const std::string dir(dirs.substr(0, colon));
    dirs = colon == std::string_view::npos ? std::string_view() : dirs.substr(colon + 1);
    const auto candidate = std::filesystem::path(dir.empty() ? "." : dir) / program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return std::nullopt;
}

int run_program(const std::vector<std::string>& argv, const std::filesystem::path& log,
                const std::function<void(std::string_view)>& on_output) {
  if (argv.empty()) throw std::invalid_argument("run_program: empty argv");
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);

  // O_CLOEXEC everywhere: another thread's child must never inherit this pipe, or the reader
  // would wait for an end of file that child holds back.
  Fd read_end, write_end;
  if (on_output) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0)
      throw std::runtime_error("pipe: " + std::string(std::strerror(errno)));
    read_end.fd = fds[0];
    write_end.fd = fds[1];
    if (write_end.fd == 3) {  // dup2(3, 3) would keep O_CLOEXEC and close it at exec
      write_end.fd = ::fcntl(3, F_DUPFD_CLOEXEC, 4);
      ::close(3);
    }
  }
  SpawnActions sa;
  posix_spawn_file_actions_addopen(&sa.actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&sa.actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND,
                                   0644);
  posix_spawn_file_actions_adddup2(&sa.actions, 1, 2);
  if (on_output) posix_spawn_file_actions_adddup2(&sa.actions, write_end.fd, 3);

  pid_t pid = 0;
  const int rc = ::posix_spawnp(&pid, args[0], &sa.actions, nullptr, args.data(), environ);
  if (rc != 0) throw std::runtime_error(argv[0] + ": cannot start: " + std::strerror(rc));
  write_end.reset();

  std::string failure;
  if (on_output) {
    std::array<char, 1 << 16> buffer;
    for (;;) {
      const ssize_t n = ::read(read_end.fd, buffer.data(), buffer.size());
      if (n == 0) break;
      if (n < 0) {
        if (errno == EINTR) continue;
        failure = std::strerror(errno);
        break;
      }
      try {
        on_output(std::string_view(buffer.data(), static_cast<std::size_t>(n)));
      } catch (...) {
        read_end.reset();  // the child sees a broken pipe and ends
        int ignored = 0;
        ::waitpid(pid, &ignored, 0);
        throw;
      }
    }
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error(argv[0] + ": waitpid: " + std::strerror(errno));
  }
  if (!failure.empty()) throw std::runtime_error(argv[0] + ": reading its output: " + failure);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

}  // namespace clearcert::sumo
