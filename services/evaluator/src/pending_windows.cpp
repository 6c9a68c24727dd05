#include "clearcert/evaluator/pending_windows.hpp"

namespace clearcert::evaluator {

PendingWindows::PendingWindows(std::size_t capacity, Clock::duration ttl)
    : capacity_(capacity), ttl_(ttl) {}

void PendingWindows::put(const WindowKey& key, PendingWindow window, Clock::time_point now) {
  std::lock_guard lock(mutex_);
  if (auto it = entries_.find(key); it != entries_.end()) {
    order_.erase(it->second.order);
    entries_.erase(it);
  }
  while (entries_.size() >= capacity_ && !order_.empty()) {
    entries_.erase(order_.front());
    order_.pop_front();
    ++evicted_;
  }
  order_.push_back(key);
  entries_.emplace(key, Entry{std::move(window), now, std::prev(order_.end())});
}

std::vector<PendingWindow> PendingWindows::take(const std::string& vehicle,
                                                const std::string& session, std::uint32_t window) {
  std::lock_guard lock(mutex_);
  std::vector<PendingWindow> out;
  auto it = entries_.lower_bound(WindowKey{vehicle, session, window, ""});
  while (it != entries_.end() && it->first.vehicle == vehicle && it->first.session == session &&
         it->first.window == window) {
    out.push_back(std::move(it->second.window));
    order_.erase(it->second.order);
    it = entries_.erase(it);
  }
  return out;
}

std::size_t PendingWindows::expire(Clock::time_point now) {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  while (!order_.empty()) {
    auto it = entries_.find(order_.front());
    if (now - it->second.added <= ttl_) break;
    entries_.erase(it);
    order_.pop_front();
    ++n;
  }
  expired_ += n;
  return n;
}

std::size_t PendingWindows::size() const {
  std::lock_guard lock(mutex_);
  return entries_.size();
}
std::uint64_t PendingWindows::evicted() const {
  std::lock_guard lock(mutex_);
  return evicted_;
}
std::uint64_t PendingWindows::expired() const {
  std::lock_guard lock(mutex_);
  return expired_;
}

}  // namespace clearcert::evaluator
