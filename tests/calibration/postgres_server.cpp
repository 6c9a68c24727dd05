#include "postgres_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <spawn.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <variant>
#include <vector>

extern char** environ;

namespace clearcert::calibration::testing {
namespace {

namespace fs = std::filesystem;

constexpr const char* kDefaultBindir = "/usr/lib/postgresql/15/bin";
constexpr int kStartAttempts = 5;

struct Output {
  int status = -1;   // the exit code; -1 when the process did not exit normally
  std::string text;  // stdout and stderr, interleaved
};

// The environment of the children without the PG* variables: a PGDATA, PGPORT or PGHOST of the
// developer's shell must not point initdb, pg_ctl or createdb at another cluster.
std::vector<std::string> child_environment() {
  std::vector<std::string> out;
  for (char** e = environ; e && *e; ++e) {
    if (std::strncmp(*e, "PG", 2) != 0) out.emplace_back(*e);
  }
  return out;
}

std::vector<char*> c_strings(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

// Runs argv[0] (a path, no PATH search, no shell) in `cwd` with stdin from /dev/null and
// returns its exit status and output. The pipe's own ends are close-on-exec, so only the
// child's stdout/stderr hold it: the read ends when the child and what it leaves running with
// those descriptors (pg_ctl's server goes to its log file instead) are done.
Output run(std::vector<std::string> argv, const fs::path& cwd) {
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0)
    throw std::runtime_error("pipe2: " + std::string(strerror(errno)));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], 1);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], 2);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  std::vector<std::string> env = child_environment();
  std::vector<char*> c_argv = c_strings(argv);
  std::vector<char*> c_env = c_strings(env);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, c_argv[0], &actions, nullptr, c_argv.data(), c_env.data());
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[1]);
  if (rc != 0) {
    close(pipe_fds[0]);
    throw std::runtime_error("cannot run " + argv[0] + ": " + strerror(rc));
  }
  Output out;
  char buffer[4096];
  for (;;) {
    const ssize_t n = read(pipe_fds[0], buffer, sizeof buffer);
    if (n > 0) {
      out.text.append(buffer, static_cast<std::size_t>(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  close(pipe_fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  out.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

bool executable(const fs::path& p) { return access(p.c_str(), X_OK) == 0; }

std::optional<fs::path> find_runuser() {
  for (const char* dir : {"/usr/sbin", "/sbin", "/usr/bin", "/bin"}) {
    if (executable(fs::path(dir) / "runuser")) return fs::path(dir) / "runuser";
  }
  return std::nullopt;
}

std::optional<fs::path> pg_config_bindir() {
  for (const char* dir : {"/usr/bin", "/usr/local/bin", "/usr/local/pgsql/bin"}) {
    const fs::path pg_config = fs::path(dir) / "pg_config";
    if (!executable(pg_config)) continue;
    Output o = run({pg_config.string(), "--bindir"}, "/");
    while (!o.text.empty() && (o.text.back() == '\n' || o.text.back() == '\r')) o.text.pop_back();
    if (o.status == 0 && !o.text.empty()) return fs::path(o.text);
  }
  return std::nullopt;
}

const char* const kServerBinaries[] = {"initdb", "pg_ctl", "postgres", "createdb", "dropdb"};

bool has_server_binaries(const fs::path& dir) {
  for (const char* b : kServerBinaries) {
    if (!executable(dir / b)) return false;
  }
  return true;
}

// The first directory with every binary the harness runs; the reason otherwise.
std::variant<fs::path, std::string> find_bindir() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("CLEARCERT_PG_BINDIR"); env && *env) {
    // An explicit choice is not second-guessed by falling back to another installation.
    if (has_server_binaries(env)) return fs::path(env);
    return std::string("CLEARCERT_PG_BINDIR=") + env +
           " lacks initdb, pg_ctl, postgres, createdb or dropdb";
  }
  if (has_server_binaries(kDefaultBindir)) return fs::path(kDefaultBindir);
  if (std::optional<fs::path> dir = pg_config_bindir(); dir && has_server_binaries(*dir)) {
    return *dir;
  }
  return std::string(
      "no PostgreSQL server binaries (initdb, pg_ctl, postgres, createdb, dropdb) in "
      "/usr/lib/postgresql/15/bin or pg_config --bindir; install postgresql-15 or set "
      "CLEARCERT_PG_BINDIR");
}

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error("socket: " + std::string(strerror(errno)));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string error = strerror(errno);
    close(fd);
    throw std::runtime_error("cannot pick a free port on 127.0.0.1: " + error);
  }
  close(fd);
  return ntohs(addr.sin_port);
}

// A value of postgresql.conf, quoted (a quote is doubled).
std::string conf_string(const std::string& value) {
  std::string out = "'";
  for (char c : value) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

std::string describe(const std::vector<std::string>& argv) {
  std::string out;
  for (const std::string& a : argv) out += (out.empty() ? "" : " ") + a;
  return out;
}

}  // namespace

bool process_gone(pid_t pid) {
  if (pid <= 0) return true;
  if (kill(pid, 0) != 0 && errno == ESRCH) return true;
  // /proc/PID/stat: "PID (comm) STATE ..."; comm may hold spaces and parentheses.
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const std::size_t close_paren = line.rfind(')');
  return close_paren != std::string::npos && close_paren + 2 < line.size() &&
         line[close_paren + 2] == 'Z';
}

std::string shared_test_database_uri() {
  if (const char* uri = std::getenv("CLEARCERT_TEST_POSTGRES_URI"); uri && *uri) return uri;
  if (PostgresServer::unavailable()) return "";
  static PostgresServer server;
  return server.uri();
}

std::optional<std::string> PostgresServer::unavailable() {
  std::variant<fs::path, std::string> bindir = find_bindir();
  if (const auto* why = std::get_if<std::string>(&bindir)) return *why;
  if (geteuid() == 0) {
    if (getpwnam("postgres") == nullptr) {
      return std::string(
          "running as root and there is no `postgres` user to run the server as (PostgreSQL "
          "refuses root; the Debian package creates the user)");
    }
    if (!find_runuser()) return std::string("running as root and runuser is missing");
  }
  return std::nullopt;
}

PostgresServer::PostgresServer(const std::vector<std::string>& settings) {
  if (std::optional<std::string> why = unavailable()) {
    throw std::runtime_error("PostgresServer: " + *why);
  }
  bindir_ = std::get<fs::path>(find_bindir());
  as_postgres_user_ = geteuid() == 0;

  std::string pattern = (fs::temp_directory_path() / "clearcert-pg-XXXXXX").string();
  if (!mkdtemp(pattern.data())) {
    throw std::runtime_error("PostgresServer: mkdtemp: " + std::string(strerror(errno)));
  }
  dir_ = pattern;
  try {
    if (as_postgres_user_) {
      const passwd* pw = getpwnam("postgres");
      if (chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0) {
        throw std::runtime_error("chown " + dir_.string() + ": " + strerror(errno));
      }
    }
    std::vector<std::string> initdb = {(bindir_ / "initdb").string(),
                                       "-D",
                                       data_directory().string(),
                                       "-A",
                                       "trust",
                                       "-U",
                                       "postgres",
                                       "--no-sync",
                                       "-E",
                                       "UTF8",
                                       "--locale=C.UTF-8",
                                       "--locale-provider=icu",
                                       "--icu-locale=en-US"};
    if (as_postgres_user_) {
      initdb.insert(initdb.begin(), {find_runuser()->string(), "-u", "postgres", "--"});
    }
    const Output o = run(initdb, dir_);
    if (o.status != 0) throw std::runtime_error(describe(initdb) + " failed:\n" + o.text);

    // The settings go into the configuration rather than through pg_ctl -o: pg_ctl hands -o to
    // a shell, and the directory's name is not ours to trust there. The port alone (digits) is
    // passed with -o, since a retry picks another one.
    {
      std::ofstream conf(data_directory() / "postgresql.conf", std::ios::app);
      conf << "\n# clearcert test harness\n"
           << "listen_addresses = '127.0.0.1'\n"
           << "unix_socket_directories = " << conf_string(dir_.string()) << "\n"
           << "fsync = on\n"
           // Crash recovery (after stop_immediate) starts by syncing the data directory: one
           // syncfs instead of an fsync per file, ~0.1 s instead of ~5 s on a loaded disk.
           << "recovery_init_sync_method = syncfs\n";
      for (const std::string& line : settings) conf << line << "\n";
      if (!conf) throw std::runtime_error("cannot append to postgresql.conf");
    }

    std::string error;
    bool started = false;
    for (int attempt = 0; attempt < kStartAttempts && !started; ++attempt) {
      port_ = free_port();  // another process may take it before the server binds: retry
      started = try_start(error);
    }
    if (!started) {
      throw std::runtime_error("PostgresServer: the server did not start in " +
                               std::to_string(kStartAttempts) + " attempts:\n" + error);
    }
    create_database("clearcert");
  } catch (...) {
    stop_quietly();  // the first error is the one to report
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
    throw;
  }
}

PostgresServer::~PostgresServer() {
  try {
    if (running()) stop("fast");
  } catch (const std::exception&) {
    stop_quietly();  // a destructor cannot report; the server must not outlive the harness
  }
  std::error_code ignored;
  fs::remove_all(dir_, ignored);
}

std::string PostgresServer::uri(const std::string& database) const {
  return "postgresql://postgres@127.0.0.1:" + std::to_string(port_) + "/" + database;
}

std::string PostgresServer::create_database(const std::string& name) {
  client("createdb", name);
  return uri(name);
}

void PostgresServer::drop_database(const std::string& name) { client("dropdb", name); }

ScratchDatabase::~ScratchDatabase() {
  try {
    server_.drop_database(name_);
  } catch (const std::exception&) {
  }
}

void PostgresServer::client(const std::string& program, const std::string& database) {
  const bool valid =
      !database.empty() && database.size() <= 63 &&
      database.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") == std::string::npos;
  if (!valid) {
    throw std::invalid_argument("PostgresServer: bad database name '" + database + "'");
  }
  const std::vector<std::string> argv = {(bindir_ / program).string(), "-h", "127.0.0.1", "-p",
                                         std::to_string(port_),        "-U", "postgres",  database};
  const Output o = run(argv, dir_);
  if (o.status != 0) {
    throw std::runtime_error(describe(argv) + " failed:\n" + o.text + "\nserver log:\n" +
                             log_tail());
  }
}

bool PostgresServer::try_start(std::string& error) {
  std::vector<std::string> argv = {(bindir_ / "pg_ctl").string(),
                                   "-D",
                                   data_directory().string(),
                                   "-l",
                                   (dir_ / "server.log").string(),
                                   "-o",
                                   "-p " + std::to_string(port_),
                                   "-w",
                                   "start"};
  if (as_postgres_user_) {
    argv.insert(argv.begin(), {find_runuser()->string(), "-u", "postgres", "--"});
  }
  const Output o = run(argv, dir_);
  if (o.status == 0) return true;
  error = describe(argv) + " failed:\n" + o.text + "\nserver log:\n" + log_tail();
  // A server that came up but not in time would hold the port and the directory.
  stop_quietly();
  return false;
}

void PostgresServer::start() {
  if (running()) throw std::logic_error("PostgresServer::start: the server is running");
  std::string error;
  // The port is the clients' address and stays; someone may hold it for a moment.
  for (int attempt = 0; attempt < kStartAttempts; ++attempt) {
    if (try_start(error)) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  throw std::runtime_error("PostgresServer::start: " + error);
}

void PostgresServer::stop_immediate() { stop("immediate"); }

void PostgresServer::stop(const char* mode) {
  const pid_t pid = postmaster_pid();
  std::vector<std::string> argv = {
      (bindir_ / "pg_ctl").string(), "-D", data_directory().string(), "-m", mode, "-w", "stop"};
  if (as_postgres_user_) {
    argv.insert(argv.begin(), {find_runuser()->string(), "-u", "postgres", "--"});
  }
  const Output o = run(argv, dir_);
  // pg_ctl -w returns once postmaster.pid is gone, which the postmaster removes just before it
  // exits: wait for the process itself, so that nothing survives the harness.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!process_gone(pid) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (o.status != 0 || !process_gone(pid)) {
    throw std::runtime_error(describe(argv) + " failed:\n" + o.text + "\nserver log:\n" +
                             log_tail());
  }
}

void PostgresServer::stop_quietly() noexcept {
  try {
    if (running()) stop("immediate");
  } catch (const std::exception&) {
    // Called on a path that already has an error to report.
  }
}

bool PostgresServer::running() const {
  const pid_t pid = postmaster_pid();
  return pid > 0 && !process_gone(pid);
}

pid_t PostgresServer::postmaster_pid() const {
  std::ifstream in(data_directory() / "postmaster.pid");
  long pid = -1;
  if (!(in >> pid) || pid <= 0) return -1;
  return static_cast<pid_t>(pid);
}

std::string PostgresServer::log_tail(std::size_t lines) const {
  std::ifstream in(dir_ / "server.log");
  std::deque<std::string> tail;
  for (std::string line; std::getline(in, line);) {
    tail.push_back(std::move(line));
    if (tail.size() > lines) tail.pop_front();
  }
  std::string out;
  for (const std::string& line : tail) out += line + "\n";
  return out.empty() ? "(empty)\n" : out;
}

}  // namespace clearcert::calibration::testing
