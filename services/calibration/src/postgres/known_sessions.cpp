#include "postgres/known_sessions.hpp"

#include <algorithm>
#include <boost/container_hash/hash.hpp>
#include <functional>

namespace clearcert::calibration::postgres {

KnownSessions::KnownSessions(std::size_t capacity)
    : capacity_(std::max<std::size_t>(1, capacity)) {}

std::uint64_t KnownSessions::key(std::string_view fingerprint, std::string_view statistic,
                                 std::string_view session) {
  const std::hash<std::string_view> hash;
  std::size_t h = hash(fingerprint);
  boost::hash_combine(h, hash(statistic));
  boost::hash_combine(h, hash(session));
  return h;
}

bool KnownSessions::contains(std::uint64_t key) {
  const std::lock_guard lock(mu_);
  if (current_.contains(key)) return true;
  if (previous_.erase(key) == 0) return false;
  insert_locked(key);
  return true;
}

void KnownSessions::add(std::span<const std::uint64_t> keys) {
  const std::lock_guard lock(mu_);
  for (const std::uint64_t k : keys) insert_locked(k);
}

void KnownSessions::forget(std::span<const std::uint64_t> keys) {
  const std::lock_guard lock(mu_);
  for (const std::uint64_t k : keys) {
    current_.erase(k);
    previous_.erase(k);
  }
}

void KnownSessions::insert_locked(std::uint64_t key) {
  if (current_.size() >= capacity_ && !current_.contains(key)) {
    previous_ = std::move(current_);
    current_.clear();
  }
  current_.insert(key);
}

}  // namespace clearcert::calibration::postgres
