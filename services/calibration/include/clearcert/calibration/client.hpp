// Client of the calibration service (proto/clearcert/v1/calibration.proto), for vehicles,
// evaluators and the `clearcert calib` CLI. Plain C++ types in and out; no gRPC or protobuf
// header leaks through this one.
//
// Every call is a blocking RPC with the configured deadline. Calls are spread over the
// replicas of the address list, and UNAVAILABLE is retried on another replica for the calls
// where that is safe (src/channel.cpp says which and why). A non-OK status is thrown as
// RpcError carrying the gRPC status code and the server's message (for INVALID_ARGUMENT it
// names the record and the field). A Client is safe to use from several threads at once.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

// The gRPC status codes, same numbers.
enum class StatusCode : int {
  kOk = 0,
  kCancelled = 1,
  kUnknown = 2,
  kInvalidArgument = 3,
  kDeadlineExceeded = 4,
  kNotFound = 5,
  kAlreadyExists = 6,
  kPermissionDenied = 7,
  kResourceExhausted = 8,
  kFailedPrecondition = 9,
  kAborted = 10,
  kOutOfRange = 11,
  kUnimplemented = 12,
  kInternal = 13,
  kUnavailable = 14,
  kDataLoss = 15,
  kUnauthenticated = 16,
};
const char* status_code_name(StatusCode code);

class RpcError : public std::runtime_error {
 public:
  RpcError(StatusCode code, const std::string& message);
  StatusCode code() const noexcept { return code_; }
  const std::string& message() const noexcept { return message_; }

 private:
  StatusCode code_;
  std::string message_;
};

struct ConnectOptions {
  // One replica "host:port", a list "host:port,host:port" of IP addresses, or a gRPC target
  // ("dns:///name:port", "ipv4:a:p,b:p"); address_list.hpp has the grammar.
  std::string address;
  // The setting `address` came from, named in the InvalidArgument a bad list throws.
  std::string address_option = "address";
  // TLS unless insecure: the CA certificate (PEM) the server's certificate must chain to;
  // empty means the system's roots.
  std::string root_certificate_pem;
  std::string tls_server_name;                 // overrides the name checked against the certificate
  bool insecure = false;                       // plaintext; local development only
  std::string token;                           // bearer token; empty sends none
  std::chrono::milliseconds deadline{10'000};  // per unary call
  std::size_t max_message_bytes = 64u << 20;   // send and receive
};

// A running WatchCalibration or WatchMonitor stream. cancel() ends it (also the destructor); the end callback
// then sees kCancelled.
class Watch {
 public:
  virtual ~Watch() = default;
  virtual void cancel() = 0;
  // Blocks until the stream has ended (cancelled, server gone, or error).
  virtual void wait() = 0;
};

class Client {
 public:
  // Creates the channel; does not wait for the server (the first call does). Throws
  // clearcert::InvalidArgument naming options.address_option for a bad address list.
  static Client connect(const ConnectOptions& options);

  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;
  ~Client();

  SubmitResult submit_residuals(std::span<const ResidualRecord> records);
  VersionInfo freeze_version(const FreezeRequest& request);
  Calibration get_calibration(const std::string& fingerprint, const std::string& statistic,
                              double eta, const VersionRef& ref);
  VersionList list_versions(const std::string& fingerprint, bool include_sessions = false);
  // Returns the version the alias pointed to before (nullopt when new).
  std::optional<std::uint64_t> set_alias(const std::string& fingerprint, const std::string& alias,
                                         std::uint64_t version);
  HeldOutMetrics evaluate_version(const EvaluateRequest& request);

  // Calls on_version (from a background thread) with the version the alias points to now,
  // then with every change; on_end once when the stream ends (kOk / kCancelled / error).
  std::unique_ptr<Watch> watch_calibration(
      const std::string& fingerprint, const std::string& alias,
      std::function<void(const VersionInfo&)> on_version,
      std::function<void(StatusCode, const std::string&)> on_end = {});

  // The coverage monitor of an alias (operator): its report now, and a stream of every change
  // (on_report from a background thread, on_end once).
  MonitorReport get_monitor(const std::string& fingerprint, const std::string& alias);
  std::unique_ptr<Watch> watch_monitor(
      const std::string& fingerprint, const std::string& alias,
      std::function<void(const MonitorReport&)> on_report,
      std::function<void(StatusCode, const std::string&)> on_end = {});

 private:
  struct Impl;
  explicit Client(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearcert::calibration
