#include "postgres/listener.hpp"

#include <poll.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <memory>
#include <utility>

namespace clearcert::calibration::postgres {
namespace {

constexpr std::chrono::milliseconds kFirstBackoff{50};
constexpr std::chrono::milliseconds kLastBackoff{500};
constexpr std::chrono::milliseconds kFirstAttemptWait{2000};
// How often the thread looks up from its socket to see whether it should stop.
constexpr int kPollMs = 100;

}  // namespace

void notify(Connection& c, std::string_view payload) {
  c.exec("SELECT pg_notify($1, $2)", Params().text(kChangeChannel).text(payload));
}

Listener::Listener(std::string uri, std::string password_file, std::function<void()> on_change)
    : uri_(std::move(uri)),
      password_file_(std::move(password_file)),
      on_change_(std::move(on_change)),
      thread_([this] { run(); }) {
  std::unique_lock lock(mutex_);
  cv_.wait_for(lock, kFirstAttemptWait, [&] { return attempted_; });
}

Listener::~Listener() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

bool Listener::stopping() {
  std::lock_guard lock(mutex_);
  return stop_;
}

bool Listener::pause(std::chrono::milliseconds d) {
  std::unique_lock lock(mutex_);
  return !cv_.wait_for(lock, d, [&] { return stop_; });
}

void Listener::run() {
  std::chrono::milliseconds backoff = kFirstBackoff;
  bool warned = false;  // once per outage, not once per attempt
  auto attempted = [&] {
    {
      std::lock_guard lock(mutex_);
      attempted_ = true;
    }
    cv_.notify_all();
  };
  do {
    std::unique_ptr<Connection> c;
    try {
      c = std::make_unique<Connection>(uri_, password_file_);
      std::string statement = "LISTEN ";
      statement.append(kChangeChannel);
      c->run(statement);
    } catch (const StoreError& e) {
      if (!warned) spdlog::warn("change listener: {} (retrying)", e.what());
      warned = true;
      attempted();
      continue;
    }
    if (warned) spdlog::info("change listener: {} is back", c->name());
    warned = false;
    backoff = kFirstBackoff;
    listening_ = true;
    attempted();
    on_change_();  // whatever changed while nobody here listened
    listen(*c);
    listening_ = false;
    if (stopping()) return;
    spdlog::warn("change listener: {}: connection lost (reconnecting)", c->name());
  } while (pause(std::exchange(backoff, std::min(2 * backoff, kLastBackoff))));
}

void Listener::listen(Connection& c) {
  PGconn* conn = c.native();
  for (;;) {
    if (stopping()) return;
    pollfd p{PQsocket(conn), POLLIN, 0};
    if (p.fd < 0) return;
    const int ready = poll(&p, 1, kPollMs);
    if (ready < 0 && errno != EINTR) return;
    // A closed socket reads as end of file: PQconsumeInput fails and the status goes bad.
    if (ready > 0 && PQconsumeInput(conn) == 0) return;
    bool changed = false;
    while (PGnotify* n = PQnotifies(conn)) {
      changed = true;
      PQfreemem(n);
    }
    if (changed) on_change_();  // one wake-up for a burst: watchers re-read the store anyway
    if (PQstatus(conn) != CONNECTION_OK) return;
  }
}

}  // namespace clearcert::calibration::postgres
