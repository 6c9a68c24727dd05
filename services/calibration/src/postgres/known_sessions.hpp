// The sessions a replica has found stored in its database, as a hint for the next batches
// (residual_windows.hpp): a batch makes the rows of the sessions the hint does not know with a
// plain INSERT, and only locks the rows of those it knows. The hint may be wrong both ways —
// another replica made a session, the database was restored, two keys hash alike — and a batch
// that finds it wrong runs again without it, so it never decides what is stored.
//
// Keys are 64-bit hashes of (fingerprint, statistic, session). Memory is bounded: when the
// current generation holds `capacity` keys it becomes the previous one, and a key found only in
// the previous generation moves back to the current one, so the sessions in use stay known.
// Thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <span>
#include <string_view>
#include <unordered_set>

namespace clearcert::calibration::postgres {

class KnownSessions {
 public:
  explicit KnownSessions(std::size_t capacity = std::size_t{1} << 17);

  static std::uint64_t key(std::string_view fingerprint, std::string_view statistic,
                           std::string_view session);

  bool contains(std::uint64_t key);
  void add(std::span<const std::uint64_t> keys);
  void forget(std::span<const std::uint64_t> keys);

 private:
  void insert_locked(std::uint64_t key);

  std::mutex mu_;
  std::size_t capacity_;
  std::unordered_set<std::uint64_t> current_, previous_;
};

}  // namespace clearcert::calibration::postgres
