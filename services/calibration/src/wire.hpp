// Conversions between the plain types of clearcert/calibration/types.hpp and their protobuf
// form. Pure copies: validation happens in the service (validation.hpp), not here.
#pragma once

#include <optional>

#include "clearcert/calibration/types.hpp"
#include "clearcert/v1/calibration.pb.h"

namespace clearcert::calibration::wire {

void to_proto(const ResidualRecord& in, v1::ResidualRecord* out);
ResidualRecord from_proto(const v1::ResidualRecord& in);
// The same into `out`, swapping the strings of `in` and `out` instead of copying them: `in`
// keeps the buffers `out` had, for a later parse (submit_messages.hpp).
void swap_from_proto(v1::ResidualRecord& in, ResidualRecord& out);

void to_proto(const SessionSelection& in, v1::SessionSelection* out);
// nullopt when no selection is set.
std::optional<SessionSelection> from_proto(const v1::SessionSelection& in);

void to_proto(const VersionInfo& in, v1::CalibrationVersion* out);
VersionInfo from_proto(const v1::CalibrationVersion& in);

void to_proto(const Proportion& in, v1::Proportion* out);
Proportion from_proto(const v1::Proportion& in);

void to_proto(const MonitorReport& in, v1::MonitorReport* out);
MonitorReport from_proto(const v1::MonitorReport& in);

}  // namespace clearcert::calibration::wire
