// Freezing a calibration version: the sessions' summaries of a selection, k and q̂ per η over
// their unit scores (calibration.hpp), stored as the fingerprint's next version. Shared by the
// FreezeVersion RPC and the coverage monitor's candidate on an alarm; inputs are validated.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

// No stored session matches the selection (a FAILED_PRECONDITION on the wire).
class NothingToFreeze : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// With an explicit list, every listed session must be among `sessions` (those that have stored
// windows): InvalidArgument naming `field`.sessions[i] otherwise.
void require_listed_sessions_present(const SessionSelection& selection,
                                     const std::vector<std::string>& sessions,
                                     const std::string& field);

// The stored version, with its number and session set. Throws InvalidArgument naming
// `selection_field` when a listed session has no residuals, NothingToFreeze when none match.
VersionInfo freeze_version(ResidualStore& store, const FreezeRequest& request,
                           std::int64_t created_at_unix_ms, const std::string& selection_field);

}  // namespace clearcert::calibration
