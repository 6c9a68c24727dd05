// COPY ... FROM STDIN in PostgreSQL's binary format, for bulk loads (the SQLite migration):
// rows are encoded as they are added and sent in chunks of about 1 MiB, so memory stays bounded
// whatever the table's size; values travel in binary as the store's parameters do (doubles bit
// for bit, infinities included). A CopyIn not finished when it goes away aborts the COPY, which
// fails the caller's transaction, and leaves the connection ready for its ROLLBACK.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "postgres/connection.hpp"

namespace clearcert::calibration::postgres {

class CopyIn {
 public:
  // Starts "COPY <table> (<columns>) FROM STDIN (FORMAT binary)" on `c`; `columns` is the
  // comma-separated column list, as many per row as row() announces.
  CopyIn(Connection& c, std::string_view table, std::string_view columns);
  ~CopyIn();
  CopyIn(const CopyIn&) = delete;
  CopyIn& operator=(const CopyIn&) = delete;

  // Starts a row of `fields` values, which must follow in column order.
  CopyIn& row(int fields);
  CopyIn& text(std::string_view value);  // text and bytea alike: the bytes as they are
  CopyIn& int64(std::int64_t value);
  CopyIn& float8(double value);
  CopyIn& null();

  // Ends the COPY; returns the rows the server stored. Throws Error with the server's reason.
  std::uint64_t finish();

 private:
  void flush();
  void abort() noexcept;

  Connection& c_;
  std::string what_;  // "COPY <table>", for messages
  std::string buffer_;
  bool open_ = true;
};

}  // namespace clearcert::calibration::postgres
