// The batched margin kernel split at its entry checks (private to the core), for a caller that
// sizes the output between the checks and the kernel: candidate_margins allocates C·F margins
// only for inputs the kernel accepts, so that a bad shape is named rather than allocated for.
#pragma once

#include <span>

#include "clearcert/trajectory.hpp"

namespace clearcert::detail {

// What certified_margins checks before it reads the futures' poses (those are checked as they
// are read): the candidates with every pose, the futures' shape and boxes, the parameters and
// equal steps. Not `out`.
void validate_margin_inputs(const EgoCandidates& ego, const AgentFutures& agents,
                            const MarginParams& params);

// certified_margins for inputs validate_margin_inputs accepted and an `out` of C·F values.
void checked_certified_margins(const EgoCandidates& ego, const AgentFutures& agents,
                               const MarginParams& params, std::span<double> out);

}  // namespace clearcert::detail
