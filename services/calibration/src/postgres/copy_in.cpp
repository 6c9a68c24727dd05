#include "postgres/copy_in.hpp"

#include <cstring>
#include <memory>

namespace clearcert::calibration::postgres {
namespace {

constexpr std::size_t kChunk = 1 << 20;

// The binary format's header: signature, flags, header extension length.
constexpr char kHeader[] = "PGCOPY\n\377\r\n\0\0\0\0\0\0\0\0\0";
constexpr std::size_t kHeaderBytes = 19;

void put_be(std::string& out, std::uint64_t v, int bytes) {
  for (int shift = 8 * (bytes - 1); shift >= 0; shift -= 8) {
    out += static_cast<char>((v >> shift) & 0xff);
  }
}

struct Clear {
  void operator()(PGresult* r) const { PQclear(r); }
};
using Owned = std::unique_ptr<PGresult, Clear>;

}  // namespace

CopyIn::CopyIn(Connection& c, std::string_view table, std::string_view columns)
    : c_(c), what_("COPY " + std::string(table)) {
  std::string sql = what_;
  sql.append(" (").append(columns).append(") FROM STDIN (FORMAT binary)");
  c_.flush_deferred();  // a BEGIN, say: a COPY cannot be pipelined
  Owned r(PQexec(c_.handle(), sql.c_str()));
  if (!r || PQresultStatus(r.get()) != PGRES_COPY_IN) {
    open_ = false;
    c_.fail(what_, r.get());
  }
  buffer_.reserve(kChunk + 4096);
  buffer_.append(kHeader, kHeaderBytes);
}

CopyIn::~CopyIn() { abort(); }

CopyIn& CopyIn::row(int fields) {
  if (buffer_.size() >= kChunk) flush();
  put_be(buffer_, static_cast<std::uint64_t>(fields), 2);
  return *this;
}

CopyIn& CopyIn::text(std::string_view value) {
  put_be(buffer_, value.size(), 4);
  buffer_.append(value);
  return *this;
}

CopyIn& CopyIn::int64(std::int64_t value) {
  put_be(buffer_, 8, 4);
  put_be(buffer_, static_cast<std::uint64_t>(value), 8);
  return *this;
}

CopyIn& CopyIn::float8(double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  put_be(buffer_, 8, 4);
  put_be(buffer_, bits, 8);
  return *this;
}

CopyIn& CopyIn::null() {
  put_be(buffer_, 0xffffffffu, 4);  // length -1
  return *this;
}

void CopyIn::flush() {
  if (buffer_.empty()) return;
  if (PQputCopyData(c_.handle(), buffer_.data(), static_cast<int>(buffer_.size())) != 1) {
    try {
      c_.fail(what_);  // the message first: ending the COPY replaces it
    } catch (...) {
      abort();
      throw;
    }
  }
  buffer_.clear();
}

std::uint64_t CopyIn::finish() {
  put_be(buffer_, 0xffffu, 2);  // the trailer: a field count of -1
  flush();
  open_ = false;
  if (PQputCopyEnd(c_.handle(), nullptr) != 1) c_.fail(what_);
  // The COPY's result, then the end of the command: the connection is idle again after it.
  Owned r(PQgetResult(c_.handle()));
  while (PGresult* more = PQgetResult(c_.handle())) PQclear(more);
  if (!r || PQresultStatus(r.get()) != PGRES_COMMAND_OK) c_.fail(what_, r.get());
  const char* n = PQcmdTuples(r.get());
  return n && *n ? std::stoull(n) : 0;
}

void CopyIn::abort() noexcept {
  if (!open_) return;
  open_ = false;
  // The server answers with an error and the transaction is failed, as the caller wants.
  if (PQputCopyEnd(c_.handle(), "aborted by the client") == 1) {
    while (PGresult* r = PQgetResult(c_.handle())) PQclear(r);
  }
}

}  // namespace clearcert::calibration::postgres
