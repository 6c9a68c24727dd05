// Reads the residuals.csv that `clearcert replay` writes into residual records for
// SubmitResiduals. Columns are found by header name, in any order:
//   required: fingerprint, statistic, session, window, m_hat, realized_hc, d_star
//   optional: site, city, vehicle, plan_time, split (others, e.g. selected, native, residual,
//             are ignored: the service recomputes the residual from m_hat and realized_hc)
// A bad header or cell throws clearcert::InvalidArgument naming "line N.column". Cells are
// plain comma-separated text: a quoted cell is an error, not a value with quotes in it.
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
  std::vector<std::size_t> lines;   // per record, its line in the file (the header is line 1)
  bool has_vehicle = false;         // the file has a vehicle column (else CsvDefaults::vehicle)
  bool has_city = false;
  bool has_split = false;
};

ResidualsCsv read_residuals_csv(std::istream& in, const CsvDefaults& defaults = {});

// Drops the records with a non-finite m_hat, realized_hc or d_star; returns how many.
std::size_t erase_non_finite(ResidualsCsv& csv);

// Checks every record as SubmitResiduals would (validation.hpp), naming a bad one by its line
// and column ("line 2201.m_hat: must be finite"), so that a file is sent whole or not at all.
// Canonicalizes each statistic ("cvar0.3" -> "cvar0.30"). Throws if there is no record.
void validate_for_submit(ResidualsCsv& csv);

}  // namespace clearcert::calibration
