// residuals.csv as `clearcert calib submit` reads it: every cell and every record checked, a
// bad one named by its line and the file's column, before anything is sent.
#include "clearcert/calibration/residuals_csv.hpp"

#include <gtest/gtest.h>

#include <sstream>

#include "clearcert/error.hpp"

namespace clearcert::calibration {
namespace {

const std::string kHeader = "fingerprint,statistic,session,window,m_hat,realized_hc,d_star\n";

std::string row(const std::string& session, const std::string& m_hat = "1.5") {
  return std::string("a7f3dab546d09f99,cvar0.3,").append(session).append(",0,").append(m_hat) +
         ",1.25,1.75\n";
}

ResidualsCsv read(const std::string& text) {
  std::istringstream in(text);
  return read_residuals_csv(in);
}

// "field: reason" of reading and validating `text`, "" if both pass.
std::string error_of(const std::string& text) {
  try {
    ResidualsCsv csv = read(text);
    validate_for_submit(csv);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(ResidualsCsv, RecordsKeepTheirLinesAndStatisticsAreCanonical) {
  ResidualsCsv csv = read(kHeader + row("s1") + "\n" + row("s2"));
  validate_for_submit(csv);
  ASSERT_EQ(csv.records.size(), 2u);
  EXPECT_EQ(csv.lines, (std::vector<std::size_t>{2, 4}));  // a blank line 3 is skipped
  EXPECT_EQ(csv.records[1].statistic, "cvar0.30");
  EXPECT_EQ(csv.records[1].realized_distance, 1.75);
}

TEST(ResidualsCsv, ABadRecordIsNamedByItsLineAndTheFilesColumn) {
  // The service names it records[200].plan_time_margin: the 200th of the batch, in its terms.
  std::string text = kHeader;
  for (int i = 0; i < 2200; ++i) text += row(std::string("s").append(std::to_string(i / 10)));
  EXPECT_EQ(error_of(text + row("s999", "nan")), "line 2202.m_hat: must be finite");
  EXPECT_EQ(error_of(text + row("s999", "inf")), "line 2202.m_hat: must be finite");
  EXPECT_EQ(error_of(kHeader + row("")), "line 2.session: must not be empty");
  EXPECT_EQ(error_of(kHeader + row("a b")),
            "line 2.session: must be at most 128 printable ASCII characters without spaces");
  EXPECT_EQ(error_of(kHeader + "fp,cvar0.304,s,0,1,1,1\n").substr(0, 17), "line 2.statistic:");
  // Without a vehicle column every record has the default, which is named as such.
  std::istringstream in(kHeader + row("s1"));
  ResidualsCsv csv = read_residuals_csv(in, {"my car", ""});
  EXPECT_THROW(
      {
        try {
          validate_for_submit(csv);
        } catch (const InvalidArgument& e) {
          EXPECT_EQ(e.field(), "vehicle");
          throw;
        }
      },
      InvalidArgument);
}

TEST(ResidualsCsv, FilesASpreadsheetMightWriteAreReadOrRefusedByName) {
  EXPECT_EQ(error_of(std::string("\xEF\xBB\xBF").append(kHeader).append(row("s1"))),
            "");  // a byte order mark
  EXPECT_EQ(error_of(kHeader.substr(0, kHeader.size() - 1) + ",m_hat\n" + row("s1")),
            "line 1: column \"m_hat\" appears twice");
  // Columns that are not read may repeat (a spreadsheet's trailing empty ones, say).
  EXPECT_EQ(error_of(kHeader.substr(0, kHeader.size() - 1) + ",note,note,,\n" +
                     row("s1").substr(0, row("s1").size() - 1) + ",a,b,,\n"),
            "");
  EXPECT_EQ(error_of(kHeader + row("\"s1\"")),
            "line 2.session: has a quote: cells are plain comma-separated text (the replay "
            "writes no quotes)");
  EXPECT_EQ(error_of(kHeader + row("s1", "1e400")),
            "line 2.m_hat: out of the range of a double: \"1e400\"");
  EXPECT_EQ(error_of(kHeader + row("s1", "1.5x")), "line 2.m_hat: not a number: \"1.5x\"");
  EXPECT_EQ(error_of(kHeader), "residuals: the file holds no record");
}

TEST(ResidualsCsv, NonFiniteRecordsAreDroppedWithTheirLinesAndSplits) {
  ResidualsCsv csv =
      read(std::string("split,").append(kHeader).append("test,") + row("s0") + "test," +
           row("s1", "inf") + "calibration," + row("s2") + "test," + row("s3", "-inf"));
  EXPECT_EQ(erase_non_finite(csv), 2u);
  ASSERT_EQ(csv.records.size(), 2u);
  // A record that stays where it is keeps its strings (a self-move emptied them).
  EXPECT_EQ(csv.records[0].session, "s0");
  EXPECT_EQ(csv.records[0].fingerprint, "a7f3dab546d09f99");
  EXPECT_EQ(csv.records[1].session, "s2");
  EXPECT_EQ(csv.splits, (std::vector<std::string>{"test", "calibration"}));
  EXPECT_EQ(csv.lines, (std::vector<std::size_t>{2, 4}));
  validate_for_submit(csv);
}

}  // namespace
}  // namespace clearcert::calibration
