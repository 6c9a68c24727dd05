// Checkpoints the SQLite store's WAL on a thread of its own, so that the one writer connection
// does not copy pages into the database file between commits (docs/benchmarks.md, "SQLite
// checkpoints off the writer").
//
// Installed as the writer's WAL hook, it replaces SQLite's auto-checkpoint. Once commits have
// added `after_pages` frames since the last request, the thread runs a PASSIVE checkpoint on its
// own connection: it waits for no reader or writer, and commits go on meanwhile. Under steady
// writes the WAL then never starts over from its beginning (a write does that only when it
// begins with every frame copied), so once the WAL holds `inline_pages` frames the writer's
// commit checkpoints inline, as SQLite's auto-checkpoint does, and the next write restarts it.
// Acknowledged commits are durable in the WAL either way; a checkpoint only moves them.
#pragma once

#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include "sqlite/connection.hpp"

namespace clearcert::calibration::sqlite {

struct CheckpointPolicy {
  int after_pages = 1000;     // SQLite's own auto-checkpoint threshold
  int inline_pages = 10'000;  // about 40 MB of WAL at 4 KiB pages
};

class Checkpointer {
 public:
  // Opens its own connection to `path` (which `writer` has created and migrated) and installs
  // the hook on `writer`, which must outlive this object. Throws StoreError.
  Checkpointer(const std::filesystem::path& path, Connection& writer, CheckpointPolicy policy);
  // Removes the hook, then stops and joins the thread (a checkpoint in progress completes).
  ~Checkpointer();
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;

 private:
  static int on_commit(void* self, sqlite3* db, const char* schema, int wal_pages);
  void run();

  Connection& writer_;
  Connection own_;
  CheckpointPolicy policy_;
  int requested_at_ = 0;  // WAL frames at the last request; the writer's commits only
  std::mutex mutex_;
  std::condition_variable wake_;
  bool requested_ = false;
  bool stopping_ = false;
  std::thread thread_;  // last: started once everything above is set
};

}  // namespace clearcert::calibration::sqlite
