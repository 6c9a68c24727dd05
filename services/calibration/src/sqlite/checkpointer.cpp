#include "sqlite/checkpointer.hpp"

namespace clearcert::calibration::sqlite {

Checkpointer::Checkpointer(const std::filesystem::path& path, Connection& writer,
                           CheckpointPolicy policy)
    : writer_(writer), own_(path, 0), policy_(policy) {
  // The checkpoint syncs the WAL before it copies and the database file after, as the writer's.
  own_.exec("PRAGMA synchronous=FULL");
  thread_ = std::thread([this] { run(); });
  sqlite3_wal_hook(writer_.handle(), &Checkpointer::on_commit, this);
}

Checkpointer::~Checkpointer() {
  sqlite3_wal_hook(writer_.handle(), nullptr, nullptr);
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

// Runs on the writer's thread inside its COMMIT, which has already succeeded: an error here
// must not turn it into a reported failure, so the inline checkpoint's result is dropped (a
// later one copies what this one did not).
int Checkpointer::on_commit(void* self, sqlite3* db, const char* schema, int wal_pages) {
  auto& c = *static_cast<Checkpointer*>(self);
  if (wal_pages >= c.policy_.inline_pages) {
    sqlite3_wal_checkpoint_v2(db, schema, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    c.requested_at_ = 0;
    return SQLITE_OK;
  }
  if (wal_pages < c.requested_at_) c.requested_at_ = 0;  // the WAL started over
  if (wal_pages - c.requested_at_ >= c.policy_.after_pages) {
    c.requested_at_ = wal_pages;
    {
      std::lock_guard lock(c.mutex_);
      c.requested_ = true;
    }
    c.wake_.notify_one();
  }
  return SQLITE_OK;
}

void Checkpointer::run() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stopping_ || requested_; });
    if (stopping_) return;
    requested_ = false;
    lock.unlock();
    // SQLITE_BUSY (another checkpoint runs) and I/O errors alike: the next request retries,
    // and the writer's inline checkpoint bounds the WAL meanwhile.
    sqlite3_wal_checkpoint_v2(own_.handle(), nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
    lock.lock();
  }
}

}  // namespace clearcert::calibration::sqlite
