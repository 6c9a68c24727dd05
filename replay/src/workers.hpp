// Worker threads that are joined whatever happens (internal). A std::thread still joinable when
// it is destroyed terminates the process, so a pool that a throw unwinds — the system refusing
// one more thread — joins what it started before the error goes on.
#pragma once

#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

namespace clearcert::replay {

class WorkerThreads {
 public:
  WorkerThreads() = default;
  WorkerThreads(const WorkerThreads&) = delete;
  WorkerThreads& operator=(const WorkerThreads&) = delete;
  ~WorkerThreads() { join(); }

  // Starts one more thread running `work`; throws std::runtime_error when it cannot start.
  template <typename F>
  void start(F&& work) {
    try {
      threads_.emplace_back(std::forward<F>(work));
    } catch (const std::system_error& e) {
      throw std::runtime_error("cannot start worker thread " + std::to_string(threads_.size() + 2) +
                               ": " + e.what());
    }
  }
  void join() {
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
    threads_.clear();
  }

 private:
  std::vector<std::thread> threads_;
};

}  // namespace clearcert::replay
