#include "postgres/connection.hpp"

#include <poll.h>

#include <cstring>
#include <map>

namespace clearcert::calibration::postgres {
namespace {

void put_be(std::string& out, std::uint64_t v, int bytes) {
  for (int shift = 8 * (bytes - 1); shift >= 0; shift -= 8) {
    out += static_cast<char>((v >> shift) & 0xff);
  }
}

std::uint64_t get_be(const char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

std::uint64_t bits_of(double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

// The options of a URI, empty values left out; nullopt-like empty map when it does not parse.
std::map<std::string, std::string> parse(const std::string& uri, bool* parsed = nullptr) {
  std::map<std::string, std::string> out;
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(uri.c_str(), &error);
  if (error) PQfreemem(error);
  if (parsed) *parsed = options != nullptr;
  if (!options) return out;
  for (const PQconninfoOption* o = options; o->keyword; ++o) {
    if (o->val && *o->val) out[o->keyword] = o->val;
  }
  PQconninfoFree(options);
  return out;
}

// The first line of a statement, shortened: enough to tell which one failed.
std::string what_of(const std::string& sql) {
  std::string s = sql.substr(0, sql.find('\n'));
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

}  // namespace

std::string database_name(const std::string& uri) {
  bool parsed = false;
  const auto options = parse(uri, &parsed);
  if (!parsed) return "(unparsable URI)";
  if (auto it = options.find("dbname"); it != options.end()) return it->second;
  if (auto it = options.find("user"); it != options.end()) return it->second;
  return "(default database)";
}

std::string redacted_uri(const std::string& uri) {
  bool parsed = false;
  auto options = parse(uri, &parsed);
  if (!parsed) return "postgresql:(unparsable URI)";
  std::string out = "postgresql://";
  if (options.count("user")) out += options["user"] + "@";
  out += options.count("host") ? options["host"] : options["hostaddr"];
  if (options.count("port")) out += ":" + options["port"];
  out += "/" + options["dbname"];
  return out;
}

bool uri_has_password(const std::string& uri) { return parse(uri).count("password") > 0; }

ArrayParam::ArrayParam(Oid element, std::size_t count) {
  put_be(bytes_, count > 0 ? 1 : 0, 4);  // dimensions (an empty array has none)
  put_be(bytes_, 0, 4);                  // no NULLs
  put_be(bytes_, element, 4);
  if (count > 0) {
    put_be(bytes_, count, 4);
    put_be(bytes_, 1, 4);  // lower bound
  }
}

ArrayParam& ArrayParam::add(std::string_view text) {
  put_be(bytes_, text.size(), 4);
  bytes_.append(text);
  return *this;
}

std::string array_literal(std::span<const std::string_view> values) {
  std::string out = "{";
  for (const std::string_view v : values) {
    if (out.size() > 1) out += ',';
    out += '"';
    for (const char ch : v) {
      if (ch == '"' || ch == '\\') out += '\\';
      out += ch;
    }
    out += '"';
  }
  out += '}';
  return out;
}

ArrayParam& ArrayParam::add(std::int64_t value) {
  put_be(bytes_, 8, 4);
  put_be(bytes_, static_cast<std::uint64_t>(value), 8);
  return *this;
}

ArrayParam& ArrayParam::add(double value) {
  put_be(bytes_, 8, 4);
  put_be(bytes_, bits_of(value), 8);
  return *this;
}

Params& Params::add(Oid type, std::string bytes) {
  types_.push_back(type);
  lengths_.push_back(static_cast<int>(bytes.size()));
  formats_.push_back(1);
  values_.push_back(std::move(bytes));
  is_null_.push_back(0);
  return *this;
}

Params& Params::int64(std::int64_t value) {
  std::string bytes;
  put_be(bytes, static_cast<std::uint64_t>(value), 8);
  return add(kInt8, std::move(bytes));
}

Params& Params::float8(double value) {
  std::string bytes;
  put_be(bytes, bits_of(value), 8);
  return add(kFloat8, std::move(bytes));
}

Params& Params::null(Oid type) {
  add(type, {});
  is_null_.back() = 1;
  return *this;
}

const char* const* Params::values() const {
  pointers_.clear();
  for (std::size_t i = 0; i < values_.size(); ++i) {
    pointers_.push_back(is_null_[i] ? nullptr : values_[i].data());
  }
  return pointers_.data();
}

std::uint64_t Result::affected() const {
  const char* n = PQcmdTuples(r_.get());
  return n && *n ? std::stoull(n) : 0;
}

std::string_view Result::text(int row, int column) const {
  return {PQgetvalue(r_.get(), row, column),
          static_cast<std::size_t>(PQgetlength(r_.get(), row, column))};
}

std::int64_t Result::int64(int row, int column) const {
  const int n = PQgetlength(r_.get(), row, column);
  if (n != 2 && n != 4 && n != 8)
    throw StoreError("postgresql: an integer of " + std::to_string(n) + " bytes");
  const std::uint64_t v = get_be(PQgetvalue(r_.get(), row, column), n);
  // Sign-extend the narrower types.
  const int unused = 64 - 8 * n;
  return unused == 0 ? static_cast<std::int64_t>(v)
                     : static_cast<std::int64_t>(v << unused) >> unused;
}

double Result::float8(int row, int column) const {
  if (PQgetlength(r_.get(), row, column) != 8) throw StoreError("postgresql: a float8 not 8 bytes");
  const std::uint64_t bits = get_be(PQgetvalue(r_.get(), row, column), 8);
  double value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

Connection::Connection(const std::string& uri, const std::string& password_file)
    : name_("postgresql " + database_name(uri)) {
  if (auto options = parse(uri); options.count("password")) password_ = options["password"];
  // expand_dbname: the URI expands in place of "dbname"; the keywords after it override it.
  std::vector<const char*> keys = {"dbname"};
  std::vector<const char*> values = {uri.c_str()};
  if (!password_file.empty()) {
    keys.push_back("passfile");
    values.push_back(password_file.c_str());
  }
  keys.push_back("client_encoding");
  values.push_back("UTF8");
  keys.push_back("fallback_application_name");
  values.push_back("clearcert-calibration");
  keys.push_back(nullptr);
  values.push_back(nullptr);
  conn_.reset(PQconnectdbParams(keys.data(), values.data(), 1));
  if (!conn_) throw Error(name_ + ": connect: out of memory", "");
  if (!ok()) {
    // Refused, unanswered or starting up: the server is not there (yet). Answered but not
    // accepted (a password, a database name): a configuration error, not worth waiting on.
    const PGPing ping = PQpingParams(keys.data(), values.data(), 1);
    raise("connect", nullptr, ping == PQPING_NO_RESPONSE || ping == PQPING_REJECT);
  }
  set_up_session();
}

void Connection::set_up_session() {
  // An acknowledged commit is flushed to the WAL on disk, whatever the server's default.
  run("SET synchronous_commit = on");
  run("SET client_min_messages = warning");  // no NOTICEs on stderr
}

void Connection::reconnect() {
  PQreset(conn_.get());
  prepared_.clear();  // a new server session has no prepared statements
  if (!ok()) fail("reconnect");
  set_up_session();
}

bool Connection::alive() {
  // A server that shuts down sends a last message, then closes: the second read sees the end.
  for (int reads = 0; reads < 4 && ok(); ++reads) {
    pollfd p{PQsocket(conn_.get()), POLLIN, 0};
    if (p.fd < 0 || poll(&p, 1, 0) <= 0 || PQconsumeInput(conn_.get()) == 0) break;
  }
  return ok();
}

void Connection::fail(std::string_view what, const PGresult* r) const {
  // A lost connection, or the server's own word that it shuts down or cannot accept us yet
  // (class 08: connection exception; 57P01-03: admin/crash shutdown, cannot connect now).
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string_view s = state ? state : "";
  raise(what, r, !ok() || s.starts_with("08") || s == "57P01" || s == "57P02" || s == "57P03");
}

void Connection::raise(std::string_view what, const PGresult* r, bool unavailable) const {
  std::string message = trimmed(r ? PQresultErrorMessage(r) : PQerrorMessage(conn_.get()));
  if (message.empty()) message = "no reply (connection lost?)";
  if (!password_.empty()) {
    for (std::size_t at; (at = message.find(password_)) != std::string::npos;) {
      message.replace(at, password_.size(), "***");
    }
  }
  std::string full = name_ + ": ";
  full.append(what).append(": ").append(message);
  if (unavailable) throw StoreUnavailable(full);
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  throw Error(full, state ? state : "");
}

Result Connection::check(PGresult* r, std::string_view what) const {
  Result result(r);  // cleared whatever happens next
  const ExecStatusType status = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) fail(what, r);
  return result;
}

Result Connection::exec(const std::string& sql, const Params& params) {
  if (!deferred_.empty()) {
    const Statement last{&sql, &params, true};
    return pipeline(&last);
  }
  auto it = prepared_.find(sql);
  if (it == prepared_.end()) {
    const std::string statement = "clearcert_" + std::to_string(prepared_.size());
    check(PQprepare(conn_.get(), statement.c_str(), sql.c_str(), params.size(), params.types()),
          "prepare \"" + what_of(sql) + "\"");
    it = prepared_.emplace(sql, statement).first;
  }
  return check(PQexecPrepared(conn_.get(), it->second.c_str(), params.size(), params.values(),
                              params.lengths(), params.formats(), 1),
               what_of(sql));
}

Result Connection::run(const std::string& sql, const Params& params) {
  if (!deferred_.empty()) {
    const Statement last{&sql, &params, false};
    return pipeline(&last);
  }
  return check(PQexecParams(conn_.get(), sql.c_str(), params.size(), params.types(),
                            params.values(), params.lengths(), params.formats(), 1),
               what_of(sql));
}

void Connection::defer_exec(const std::string& sql, Params params) {
  deferred_.push_back({sql, std::move(params), true});
}

void Connection::defer_run(std::string sql) { deferred_.push_back({std::move(sql), {}, false}); }

void Connection::flush_deferred() {
  if (!deferred_.empty()) pipeline(nullptr);
}

Result Connection::pipeline(const Statement* last) {
  const std::vector<Deferred> deferred = std::move(deferred_);  // sent now, whatever happens
  deferred_.clear();
  std::vector<Statement> statements;
  for (const Deferred& d : deferred) statements.push_back({&d.sql, &d.params, d.prepared});
  if (last) statements.push_back(*last);
  // What went out, in order: a Parse (a statement prepared on its first use) or a statement.
  struct Sent {
    const std::string* sql;
    std::string prepared_as;  // a Parse: the statement's name
  };
  std::vector<Sent> sent;
  std::unordered_map<std::string_view, std::string> parsing;  // prepared by this pipeline
  PGconn* c = conn_.get();
  if (PQenterPipelineMode(c) != 1) fail("pipeline mode");  // not idle: a bug, or gone
  for (const Statement& s : statements) {
    const Params& p = *s.params;
    int queued = 0;
    if (s.prepared) {
      const std::string* name = nullptr;
      if (auto it = prepared_.find(*s.sql); it != prepared_.end()) {
        name = &it->second;
      } else if (auto at = parsing.find(*s.sql); at != parsing.end()) {
        name = &at->second;
      } else {
        std::string fresh = "clearcert_" + std::to_string(prepared_.size() + parsing.size());
        if (PQsendPrepare(c, fresh.c_str(), s.sql->c_str(), p.size(), p.types()) != 1) break;
        sent.push_back({s.sql, fresh});
        name = &parsing.emplace(*s.sql, std::move(fresh)).first->second;
      }
      queued =
          PQsendQueryPrepared(c, name->c_str(), p.size(), p.values(), p.lengths(), p.formats(), 1);
    } else {
      queued = PQsendQueryParams(c, s.sql->c_str(), p.size(), p.types(), p.values(), p.lengths(),
                                 p.formats(), 1);
    }
    if (queued != 1) break;
    sent.push_back({s.sql, {}});
  }
  if (sent.size() < statements.size() + parsing.size() || PQpipelineSync(c) != 1) {
    try {
      fail("send pipeline");
    } catch (...) {  // the error as libpq saw it, then the session made again
      abandon_pipeline();
      throw;
    }
  }

  // Each command's result, then a null; the commands after a failure come back aborted; then
  // the Sync's PGRES_PIPELINE_SYNC.
  struct Clear {
    void operator()(PGresult* r) const { PQclear(r); }
  };
  std::unique_ptr<PGresult, Clear> failed, result;
  std::string failed_what;
  bool answered = true;  // every reply read, the Sync's too
  for (std::size_t i = 0; i < sent.size() && answered; ++i) {
    std::unique_ptr<PGresult, Clear> r(PQgetResult(c));
    const std::string what = sent[i].prepared_as.empty()
                                 ? what_of(*sent[i].sql)
                                 : "prepare \"" + what_of(*sent[i].sql) + "\"";
    if (!r) {  // the connection broke
      answered = false;
      if (failed_what.empty()) failed_what = what;
      break;
    }
    while (PGresult* more = PQgetResult(c)) PQclear(more);
    const ExecStatusType status = PQresultStatus(r.get());
    if (status == PGRES_PIPELINE_ABORTED) continue;
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
      if (failed_what.empty()) {
        failed_what = what;
        failed = std::move(r);
      }
    } else if (!sent[i].prepared_as.empty()) {
      prepared_.emplace(*sent[i].sql, sent[i].prepared_as);
    } else if (i + 1 == sent.size() && last) {
      result = std::move(r);
    }
  }
  if (answered) {
    std::unique_ptr<PGresult, Clear> sync(PQgetResult(c));
    answered = sync && PQresultStatus(sync.get()) == PGRES_PIPELINE_SYNC;
    if (!answered && failed_what.empty()) failed_what = "pipeline: no end";
  }
  if (!answered) {
    try {
      fail(failed_what, failed.get());
    } catch (...) {
      abandon_pipeline();
      throw;
    }
  }
  PQexitPipelineMode(c);
  if (!failed_what.empty()) fail(failed_what, failed.get());
  return Result(result.release());
}

void Connection::abandon_pipeline() {
  // Where the pipeline stands is unknown: a live session is made again rather than read to an
  // end that may not come (the server rolls back what it had begun); a broken one is made
  // again by the next lease (alive(), reconnect()).
  if (!ok()) return;
  try {
    reconnect();
  } catch (const StoreError&) {
    // Not ok() now: the next lease tries again.
  }
}

Transaction::Transaction(Connection& c, std::string_view mode) : c_(c) {
  // Deferred: it costs no round trip of its own.
  c_.defer_run(mode.empty() ? std::string("BEGIN") : "BEGIN " + std::string(mode));
}

Transaction::~Transaction() {
  c_.discard_deferred();  // never sent: nothing to undo
  if (c_.ok() && PQtransactionStatus(c_.handle()) != PQTRANS_IDLE) {
    try {
      c_.run("ROLLBACK");
    } catch (const StoreError&) {
      // The connection broke meanwhile: the server rolls the transaction back itself.
    }
  }
}

void Transaction::commit() {
  // With the statements deferred to it; if one of them fails, COMMIT does not run and the
  // transaction stays open (failed) for the destructor's ROLLBACK.
  const Result r = c_.run("COMMIT");
  // COMMIT of a transaction that failed earlier "succeeds" with the tag ROLLBACK.
  if (r.status() != "COMMIT") {
    throw Error(c_.name() + ": commit: the transaction was rolled back", "");
  }
}

}  // namespace clearcert::calibration::postgres
