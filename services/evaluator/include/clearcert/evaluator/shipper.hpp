// Ships spooled residuals to the calibration service in batches, from its own thread.
//
// Rows that arrive linger: a shipment starts once `batch_size` rows wait, or `linger` after the
// first of them was spooled (0: at once). A vehicle at 10 Hz spools about 30 rows a second, and
// the calibration store's cost is per batch far more than per row (docs/benchmarks.md, "What a
// vehicle's shipper sends"): a fleet's database held about 10 times the vehicles with a 1 s
// linger as with none, and 40 times with 10 s. Rows left by an earlier run, or waiting for a retry, do not linger;
// nor do those waiting at the destructor, which ships them unless the service was unreachable.
//
// Loop: read up to `batch_size` unshipped rows (oldest first), submit them, mark them shipped
// only after the acknowledgement, call `on_shipped`. A failed submission (service down,
// timeout) leaves the rows in the spool and retries after `retry`; the spool grows meanwhile
// and drains when the service is back. A batch refused as invalid is retried row by row so
// that one bad row (marked rejected, logged) cannot block the rest forever.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <span>
#include <thread>

#include "clearcert/evaluator/spool.hpp"

namespace clearcert::evaluator {

class ResidualShipper {
 public:
  // `submit` throws on failure; `invalid` tells a permanent refusal (the rows are invalid)
  // apart from a transient one.
  using Submit = std::function<void(std::span<const ResidualRow>)>;
  using IsInvalid = std::function<bool(const std::exception&)>;
  using Shipped = std::function<void(std::span<const ResidualRow>)>;

  ResidualShipper(ResidualSpool& spool, Submit submit, IsInvalid invalid, Shipped on_shipped,
                  std::size_t batch_size, std::chrono::milliseconds retry, std::size_t keep_shipped,
                  std::chrono::milliseconds linger);
  ~ResidualShipper();  // ships what lingers (see above), then stops
  ResidualShipper(const ResidualShipper&) = delete;
  ResidualShipper& operator=(const ResidualShipper&) = delete;

  void notify(std::size_t rows);  // `rows` new rows were spooled

  std::uint64_t shipped() const { return shipped_; }
  std::uint64_t failures() const { return failures_; }
  std::uint64_t rejected() const { return rejected_; }

 private:
  void run();
  // Returns false when the service could not be reached.
  bool ship(const std::vector<ResidualRow>& rows);
  // Ships every row unshipped when it starts; false when the service (or the spool) failed.
  bool drain();

  ResidualSpool& spool_;
  Submit submit_;
  IsInvalid invalid_;
  Shipped on_shipped_;
  std::size_t batch_size_;
  std::chrono::milliseconds retry_;
  std::size_t keep_shipped_;
  std::chrono::milliseconds linger_;
  std::atomic<std::uint64_t> shipped_{0}, failures_{0}, rejected_{0};
  bool outage_logged_ = false;  // shipper thread only
  std::mutex mutex_;
  std::condition_variable wake_;
  bool pending_ = true;      // look at the spool once at start: rows left by an earlier run
  std::size_t waiting_ = 0;  // rows notified since the last shipment started
  // When the first of them was spooled; the epoch for rows that must not linger.
  std::chrono::steady_clock::time_point first_waiting_{};
  bool reachable_ = true;  // the last shipment reached the service
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace clearcert::evaluator
