// Reads the residuals.csv that `clearcert replay` writes into residual records for
// SubmitResiduals. Columns are found by header name, in any order:
//   required: fingerprint, statistic, session, window, m_hat, realized_hc, d_star
//   optional: site, city, vehicle, plan_time, split (others, e.g. selected, native, residual,
//             are ignored: the service recomputes the residual from m_hat and realized_hc)
// A bad header or cell throws clearcert::InvalidArgument naming "line N.column".
#pragma once

#include <istream>
#include <string>
#include <vector>

#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

struct CsvDefaults {
  std::string vehicle = "replay";  // when there is no vehicle column
  std::string city;                // when there is no city column
};

struct ResidualsCsv {
  std::vector<ResidualRecord> records;
  std::vector<std::string> splits;  // per record ("calibration" / "test"), empty without column
};

ResidualsCsv read_residuals_csv(std::istream& in, const CsvDefaults& defaults = {});

}  // namespace clearcert::calibration
