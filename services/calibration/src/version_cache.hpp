// Versions are immutable, so one read from the store can be served from memory for good:
// GetCalibration and watch streams then cost one alias read at most. Bounded; when full it
// starts over (cheap, and correct, since every entry can be read again).
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

class VersionCache {
 public:
  explicit VersionCache(ResidualStore& store) : store_(store) {}

  // The version without its session set, or nullopt when the store has no such version.
  std::optional<VersionInfo> get(const std::string& fingerprint, std::uint64_t version) {
    const auto key = std::make_pair(fingerprint, version);
    {
      std::lock_guard lock(mutex_);
      if (const auto it = cache_.find(key); it != cache_.end()) return it->second;
    }
    std::optional<VersionInfo> v = store_.get_version(fingerprint, version);
    if (v) {
      std::lock_guard lock(mutex_);
      if (cache_.size() >= kMaxEntries) cache_.clear();
      cache_.emplace(key, *v);
    }
    return v;
  }

 private:
  static constexpr std::size_t kMaxEntries = 4096;
  ResidualStore& store_;
  std::mutex mutex_;
  std::map<std::pair<std::string, std::uint64_t>, VersionInfo> cache_;
};

}  // namespace clearcert::calibration
