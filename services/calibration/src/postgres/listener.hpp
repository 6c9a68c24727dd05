// Changes across processes that share one PostgreSQL database, over LISTEN/NOTIFY (no
// polling). A writer calls notify() inside the transaction that creates a version or moves an
// alias; PostgreSQL delivers the notification when, and only if, that transaction commits, and
// after its rows are visible to every new snapshot. A Listener holds a connection of its own
// that LISTENs, waits on its socket and calls `on_change` for every notification, and once
// after every (re)connect, because changes made while it was away were not heard. A lost
// connection is made again with backoff (50 ms doubling to 500 ms). A connection that is lost
// without the peer closing it (a network partition) is noticed only as TCP notices it: set
// libpq's keepalives_* or tcp_user_timeout in the URI where that matters.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include "postgres/connection.hpp"

namespace clearcert::calibration::postgres {

// The one channel of the calibration store; the payload is the fingerprint that changed.
inline constexpr std::string_view kChangeChannel = "clearcert_calibration_changes";

// Queues a notification with `payload` on kChangeChannel in the open transaction of `c`.
void notify(Connection& c, std::string_view payload);

class Listener {
 public:
  // Starts the thread and waits (at most 2 s) for its first attempt to connect, so that a
  // database that is up is listened to on return; a database that is down is not waited for.
  Listener(std::string uri, std::string password_file, std::function<void()> on_change);
  ~Listener();  // stops the thread, within one poll interval
  Listener(const Listener&) = delete;
  Listener& operator=(const Listener&) = delete;

  // True while the connection is up and LISTENing.
  bool listening() const { return listening_; }

 private:
  void run();
  // Delivers notifications until the connection is lost or stop is asked.
  void listen(Connection& c);
  bool stopping();
  // Sleeps for `d` unless stop is asked first; false when it was.
  bool pause(std::chrono::milliseconds d);

  const std::string uri_;
  const std::string password_file_;
  const std::function<void()> on_change_;
  std::atomic<bool> listening_{false};
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool attempted_ = false;  // the first connect attempt is over
  std::thread thread_;      // last: starts once everything above exists
};

}  // namespace clearcert::calibration::postgres
