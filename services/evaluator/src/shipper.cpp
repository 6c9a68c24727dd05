#include "clearcert/evaluator/shipper.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace clearcert::evaluator {

ResidualShipper::ResidualShipper(ResidualSpool& spool, Submit submit, IsInvalid invalid,
                                 Shipped on_shipped, std::size_t batch_size,
                                 std::chrono::milliseconds retry, std::size_t keep_shipped,
                                 std::chrono::milliseconds linger)
    : spool_(spool),
      submit_(std::move(submit)),
      invalid_(std::move(invalid)),
      on_shipped_(std::move(on_shipped)),
      batch_size_(batch_size),
      retry_(retry),
      keep_shipped_(keep_shipped),
      linger_(linger),
      thread_([this] { run(); }) {}

ResidualShipper::~ResidualShipper() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ResidualShipper::notify(std::size_t rows) {
  {
    std::lock_guard lock(mutex_);
    if (!pending_) first_waiting_ = std::chrono::steady_clock::now();
    pending_ = true;
    waiting_ += rows;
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

bool ResidualShipper::drain() {
  try {
    // The rows spooled by now. Those spooled meanwhile were notified: they wait for a batch
    // or a linger of their own rather than going out with this shipment's last, short batch.
    for (std::size_t left = spool_.unshipped_count(); left > 0;) {
      const std::vector<ResidualRow> rows = spool_.unshipped(std::min(left, batch_size_));
      if (rows.empty()) break;
      if (!ship(rows)) return false;
      left -= std::min(left, rows.size());
    }
    spool_.prune_shipped(keep_shipped_);
  } catch (const std::exception& e) {  // the spool itself failed: keep trying
    spdlog::error("shipper: {}", e.what());
    return false;
  }
  return true;
}

void ResidualShipper::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    if (!pending_) {
      wake_.wait(lock, [this] { return stop_ || pending_; });
      continue;
    }
    // Linger for a fuller batch; the destructor ships what lingers when it stops.
    wake_.wait_until(lock, first_waiting_ + linger_,
                     [this] { return stop_ || waiting_ >= batch_size_; });
    if (stop_) break;
    pending_ = false;
    waiting_ = 0;
    lock.unlock();
    const bool reachable = drain();
    lock.lock();
    reachable_ = reachable;
    if (!reachable) {
      pending_ = true;      // try again after the retry delay, or sooner when stopped
      first_waiting_ = {};  // and then at once
      wake_.wait_for(lock, retry_, [this] { return stop_; });
    }
  }
  if (pending_ && reachable_) {
    lock.unlock();
    drain();
  }
}

}  // namespace clearcert::evaluator
