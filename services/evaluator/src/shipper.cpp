#include "clearcert/evaluator/shipper.hpp"

#include <spdlog/spdlog.h>

namespace clearcert::evaluator {

ResidualShipper::ResidualShipper(ResidualSpool& spool, Submit submit, IsInvalid invalid,
                                 Shipped on_shipped, std::size_t batch_size,
                                 std::chrono::milliseconds retry, std::size_t keep_shipped)
    : spool_(spool),
      submit_(std::move(submit)),
      invalid_(std::move(invalid)),
      on_shipped_(std::move(on_shipped)),
      batch_size_(batch_size),
      retry_(retry),
      keep_shipped_(keep_shipped),
      thread_([this] { run(); }) {}

ResidualShipper::~ResidualShipper() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ResidualShipper::notify() {
  {
    std::lock_guard lock(mutex_);
    pending_ = true;
  }
  wake_.notify_all();
}

bool ResidualShipper::ship(const std::vector<ResidualRow>& rows) {
  try {
    submit_(rows);
  } catch (const std::exception& e) {
    if (!invalid_(e)) {
      ++failures_;
      if (!outage_logged_) {  // once per outage, not every retry
        spdlog::warn("shipper: calibration service unreachable, residuals stay spooled: {}",
                     e.what());
        outage_logged_ = true;
      }
      return false;
    }
    if (rows.size() > 1) {  // find the bad row(s): ship one by one
      for (const ResidualRow& r : rows) {
        if (!ship({r})) return false;
      }
      return true;
    }
    spdlog::error("shipper: calibration service rejected residual {} {} #{}: {}",
                  rows[0].fingerprint, rows[0].session, rows[0].window, e.what());
    const std::int64_t id = rows[0].id;
    spool_.mark_rejected(std::span(&id, 1));
    ++rejected_;
    return true;
  }
  std::vector<std::int64_t> ids;
  ids.reserve(rows.size());
  for (const ResidualRow& r : rows) ids.push_back(r.id);
  spool_.mark_shipped(ids);
  if (outage_logged_) {
    spdlog::info("shipper: calibration service reachable again, draining the spool");
    outage_logged_ = false;
  }
  shipped_ += rows.size();
  if (on_shipped_) on_shipped_(rows);
  return true;
}

void ResidualShipper::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    if (!pending_) {
      wake_.wait(lock, [this] { return stop_ || pending_; });
      continue;
    }
    pending_ = false;
    lock.unlock();
    bool reachable = true;
    try {
      for (;;) {
        const std::vector<ResidualRow> rows = spool_.unshipped(batch_size_);
        if (rows.empty()) break;
        if (!ship(rows)) {
          reachable = false;
          break;
        }
      }
      spool_.prune_shipped(keep_shipped_);
    } catch (const std::exception& e) {  // the spool itself failed: keep trying
      reachable = false;
      spdlog::error("shipper: {}", e.what());
    }
    lock.lock();
    if (!reachable) {
      pending_ = true;  // try again after the retry delay, or sooner when stopped
      wake_.wait_for(lock, retry_, [this] { return stop_; });
    }
  }
}

}  // namespace clearcert::evaluator
