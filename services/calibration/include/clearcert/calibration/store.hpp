// The calibration store: ONE narrow interface over the durable state of the service —
// residuals, immutable versions and mutable aliases, all partitioned by pipeline fingerprint
// (Assumption 1: nothing here ever mixes two fingerprints).
//
// Contract for every implementation (SQLite now, PostgreSQL planned):
//   - each call is atomic and a write that returns is durable (survives a killed process and
//     a power cut as far as the medium allows); an implementation may commit concurrent
//     append_residuals calls together (group commit) as long as each stays all-or-nothing;
//   - append_residuals is all-or-nothing and idempotent on (fingerprint, statistic, session,
//     window): a stored key is acknowledged again and left as it was (first write wins);
//   - versions are immutable: there is no update or delete; create_version allocates the next
//     version number of its fingerprint (1, 2, ...) atomically;
//   - inputs are already validated by the service; failures of the back end are thrown as
//     StoreError (StoreUnavailable while it cannot be reached at all), a missing version for an
//     alias as NotFound.
// Nothing back-end specific (SQL, handles, error codes) appears in this header.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The back end cannot be reached now (a database server down or restarting); the call did
// nothing or its outcome is unknown, and another replica or a later attempt may succeed.
class StoreUnavailable : public StoreError {
 public:
  using StoreError::StoreError;
};

class NotFound : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One stored window, as the conformal core needs it; `unit` indexes WindowSet::sessions.
struct StoredWindow {
  std::size_t unit = 0;
  std::uint32_t window = 0;
  double plan_time_margin = 0;           // m̂
  double realized_certified_margin = 0;  // h_c(τ, O*)
  double realized_distance = 0;          // d*
};

// Windows grouped by unit: sessions[u] is the session of unit u (ascending), windows are
// ordered by unit, then window.
struct WindowSet {
  std::vector<std::string> sessions;
  std::vector<StoredWindow> windows;
};

// What one session contributes, kept up to date on ingest so that a freeze costs sessions,
// not windows. Every field is a max, a min or a count over the session's stored windows, so
// it does not depend on the order they arrived in.
struct SessionSummary {
  std::uint64_t windows = 0;
  double unit_score = 0;      // max_w window_residual(m̂, h_c): the conformal unit score
  double coverage_slack = 0;  // min_w (d* − m̂)
};

// summaries[u] is the summary of sessions[u] (ascending), exactly the sessions list_windows
// returns for the same selection.
struct SessionSummaries {
  std::vector<std::string> sessions;
  std::vector<SessionSummary> summaries;
};

// Summaries with the store's id of each session (ResidualStore::list_session_summaries_by_id):
// ids[u] is the id of sessions[u], ascending. `newest` is the largest id of any session the
// read could see, of every fingerprint and time (0 for none): where to go on from next time.
struct NumberedSessionSummaries {
  std::vector<std::uint64_t> ids;
  std::vector<std::string> sessions;
  std::vector<SessionSummary> summaries;
  std::uint64_t newest = 0;
};

// The summaries of a window set, computed from its windows: the reference every store's
// list_session_summaries must equal, and the default for a store that keeps none.
SessionSummaries summarize_windows(const WindowSet& set);

// What one retention pass removed (ResidualStore::retire_windows_before).
struct RetireResult {
  std::uint64_t sessions = 0;  // sessions newly retired
  std::uint64_t windows = 0;   // raw windows deleted
};

// The coverage monitor's durable record of one (fingerprint, alias, version) it follows
// (docs/calibration-service.md, "Coverage monitor"). The store keeps it opaque: `calibration`
// and `state` are the monitor's encodings; `units` are the sessions it has taken, in order.
struct MonitorUnit {
  std::string session;
  double unit_score = 0;
};

struct MonitorRecord {
  std::string fingerprint;
  std::string alias;
  std::uint64_t version = 0;
  std::uint64_t revision = 0;  // 0: not stored yet; every save stores revision + 1
  std::string calibration;     // stored with revision 1 and never changed
  std::string state;
  std::int64_t updated_at_unix_ms = 0;
  std::vector<MonitorUnit> units;  // only when loaded with units
};

// What the metrics show of a store.
struct StoreStats {
  std::vector<std::pair<std::string, std::uint64_t>> versions;  // per fingerprint, ascending
  std::optional<std::uint64_t> bytes;  // its size on disk; nullopt where unknown
};

class ResidualStore {
 public:
  virtual ~ResidualStore() = default;

  virtual SubmitResult append_residuals(std::span<const ResidualRecord> records) = 0;

  // The windows of the selected sessions of one fingerprint and statistic. An explicit list
  // selects exactly the listed sessions that have windows.
  virtual WindowSet list_windows(const std::string& fingerprint, const std::string& statistic,
                                 const SessionSelection& selection) = 0;

  // The summaries of the sessions list_windows would select, read without reading windows
  // (both stores maintain them in the transaction that stores the windows). The default
  // computes them from list_windows.
  virtual SessionSummaries list_session_summaries(const std::string& fingerprint,
                                                  const std::string& statistic,
                                                  const SessionSelection& selection) {
    return summarize_windows(list_windows(fingerprint, statistic, selection));
  }

  // For a reader that follows new sessions (the coverage monitor) at a cost in what changed,
  // not in what is stored. Every session has an id, above every id of a session created before
  // it. Returns, ascending by id, the sessions of (fingerprint, statistic) whose every window has
  // a plan time in `range` and whose id is above `after` or in `ids`. Where writers run
  // concurrently (PostgreSQL), a session may become visible after a session with a larger id,
  // while its transaction commits: such a reader re-reads a margin below its newest id.
  virtual NumberedSessionSummaries list_session_summaries_by_id(
      const std::string& fingerprint, const std::string& statistic, const TimeRange& range,
      std::uint64_t after, std::span<const std::uint64_t> ids) = 0;

  // Stores `version` (its `version` field is ignored; `sessions` is the exact session set)
  // under the next number of its fingerprint and returns that number.
  virtual std::uint64_t create_version(const VersionInfo& version) = 0;

  // Versions come back without their session set; version_sessions reads it.
  virtual std::optional<VersionInfo> get_version(const std::string& fingerprint,
                                                 std::uint64_t version) = 0;
  // The highest version of the fingerprint; of the statistic too when one is given.
  virtual std::optional<VersionInfo> latest_version(
      const std::string& fingerprint, const std::optional<std::string>& statistic) = 0;
  virtual std::vector<VersionInfo> list_versions(const std::string& fingerprint) = 0;
  virtual std::vector<std::string> version_sessions(const std::string& fingerprint,
                                                    std::uint64_t version) = 0;

  // Points the alias at an existing version of the fingerprint (NotFound otherwise); returns
  // the version it pointed to before.
  virtual std::optional<std::uint64_t> set_alias(const std::string& fingerprint,
                                                 const std::string& alias,
                                                 std::uint64_t version) = 0;
  virtual std::optional<std::uint64_t> get_alias(const std::string& fingerprint,
                                                 const std::string& alias) = 0;
  virtual std::vector<std::pair<std::string, std::uint64_t>> list_aliases(
      const std::string& fingerprint) = 0;

  // Retention (docs/calibration-service.md, "Retention"). Every session belongs to the UTC day
  // (days since the Unix epoch, server clock) its first window was stored on. Deletes the raw
  // windows of every session of a day before `first_kept_day` and marks it retired, in
  // batches of sessions (each batch one transaction). A retired session keeps its summary,
  // its tags and its place in every version; windows sent for it later are acknowledged as
  // duplicates and not stored. The default: a store that keeps no retention throws StoreError.
  virtual RetireResult retire_windows_before(std::int64_t first_kept_day) {
    (void)first_kept_day;
    throw StoreError("this store does not implement retention");
  }

  // The coverage monitor's record of (fingerprint, alias, version), with its units when asked.
  virtual std::optional<MonitorRecord> load_monitor(const std::string& fingerprint,
                                                    const std::string& alias,
                                                    std::uint64_t version, bool with_units) = 0;
  // Compare-and-set, so that replicas sharing a database never apply a pass twice: stores
  // `record` (its `units` ignored) with `new_units` appended as revision record.revision + 1
  // if the stored revision is still record.revision (none stored for 0), and returns true;
  // returns false, changing nothing, when another writer saved first.
  virtual bool save_monitor(const MonitorRecord& record,
                            std::span<const MonitorUnit> new_units) = 0;
  // Every (fingerprint, version) the alias points to now, by fingerprint.
  virtual std::vector<std::pair<std::string, std::uint64_t>> alias_targets(
      const std::string& alias) = 0;

  // Versions per fingerprint and the size on disk (SQLite: the file and its WAL; PostgreSQL:
  // pg_database_size). The default knows nothing.
  virtual StoreStats stats() { return {}; }

  // For back ends that several processes share: calls `on_change` (from a thread of the
  // store's, so it must be quick) whenever another process may have created a version or moved
  // an alias. Called at most once. The default does nothing: a store with one writer process
  // has no changes but those its own process already knows of.
  virtual void subscribe_changes(std::function<void()> on_change) { (void)on_change; }

  // Returns when the store can serve calls now (connecting and migrating first when it has
  // not yet); throws StoreError, StoreUnavailable while the back end cannot be reached.
  // Cheap: health checks call it about twice a second. The default always returns.
  virtual void check_available() {}
};

}  // namespace clearcert::calibration
