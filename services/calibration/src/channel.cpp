#include "channel.hpp"

#include "clearcert/calibration/address_list.hpp"

namespace clearcert::calibration {
namespace {

// round_robin: one subchannel per replica (each address of the list, each address record of a
// dns: name), every call to the next READY one. A replica that dies or shuts down drops its
// connection (or sends GOAWAY) and leaves the rotation until it accepts connections again.
// No client-side health checking: its Watch stream, held open to every replica, would make a
// replica's graceful shutdown wait out its whole grace period; a replica that answers
// UNAVAILABLE (its database gone) is skipped by the retries below instead.
//
// What is retried, on UNAVAILABLE only, up to 4 attempts, each on the next replica of the
// rotation. The backoff is short (20, 60, 180 ms, gRPC adds ±20 % jitter: about 0.3 s in all,
// measured 0.25 s) because it
// only has to outlast a replica's dying connection; when no replica is up, longer waits would
// not help, and every client here (the shipper, the watcher, the CLI's watch) already retries
// on its own schedule:
//   - SubmitResiduals: idempotent. The store keeps the first write of (fingerprint, statistic,
//     session, window), so a retry of a batch that a dying replica had committed stores nothing
//     twice (its reply then counts those rows as duplicates).
//   - GetCalibration, ListVersions, EvaluateVersion, WatchCalibration, GetMonitor,
//     WatchMonitor: they only read. gRPC
//     retries a stream only until its first message, so a watch that was already delivering is
//     not replayed; its owner reconnects (the evaluator's watcher, `clearcert calib watch`).
// Not retried by the policy: FreezeVersion (each call creates a version, so a retry after a
// commit whose reply was lost would create a second one) and SetAlias (its reply, the previous
// version, would be wrong after such a retry). An operator who sees UNAVAILABLE there reads
// `calib versions` and decides. gRPC's transparent retries still apply to them: those resend
// only a call that never reached the server, which is safe for every method.
//
// Calls are not wait_for_ready: round_robin never picks a replica that is not READY, so while
// one replica is up a call goes there at once, and when none is, a call fails fast with
// UNAVAILABLE instead of sitting out its deadline. The shipper then keeps the residuals spooled
// and tries again on its own schedule; the CLI says so at once.
constexpr const char* kServiceConfig = R"json({
  "loadBalancingConfig": [{"round_robin": {}}],
  "methodConfig": [{
    "name": [
      {"service": "clearcert.v1.Calibration", "method": "SubmitResiduals"},
      {"service": "clearcert.v1.Calibration", "method": "GetCalibration"},
      {"service": "clearcert.v1.Calibration", "method": "ListVersions"},
      {"service": "clearcert.v1.Calibration", "method": "EvaluateVersion"},
      {"service": "clearcert.v1.Calibration", "method": "WatchCalibration"},
      {"service": "clearcert.v1.Calibration", "method": "GetMonitor"},
      {"service": "clearcert.v1.Calibration", "method": "WatchMonitor"}
    ],
    "retryPolicy": {
      "maxAttempts": 4,
      "initialBackoff": "0.02s",
      "maxBackoff": "0.2s",
      "backoffMultiplier": 3,
      "retryableStatusCodes": ["UNAVAILABLE"]
    }
  }]
})json";

}  // namespace

std::shared_ptr<grpc::Channel> make_channel(const ConnectOptions& options) {
  const std::string target = grpc_target(options.address, options.address_option);
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (options.insecure) {
    credentials = grpc::InsecureChannelCredentials();
  } else {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = options.root_certificate_pem;
    credentials = grpc::SslCredentials(ssl);
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
  args.SetMaxSendMessageSize(static_cast<int>(options.max_message_bytes));
  args.SetServiceConfigJSON(kServiceConfig);
  // Ours, not one a DNS TXT record might carry.
  args.SetInt(GRPC_ARG_SERVICE_CONFIG_DISABLE_RESOLUTION, 1);
  // A request larger than the retry buffer (default 256 KiB) is committed at once and never
  // retried; a batch of residuals can be far larger, up to the message limit.
  args.SetInt(GRPC_ARG_PER_RPC_RETRY_BUFFER_SIZE, static_cast<int>(options.max_message_bytes));
  // A replica that comes back rejoins the rotation within 5 s, not gRPC's default of up to
  // 120 s: until it has, the others carry everything, and losing one more would leave none.
  // A refused connection attempt every 5 s per client costs a dead replica's host nothing.
  // The first reconnect stays at gRPC's 1 s.
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 5000);
  if (!options.tls_server_name.empty()) {
    args.SetSslTargetNameOverride(options.tls_server_name);
  } else if ((target.starts_with("ipv4:") || target.starts_with("ipv6:")) &&
             target.find(',') != std::string::npos) {
    // An ipv4:/ipv6: list would otherwise be its own authority, "a:p,b:p", which no
    // certificate names; the first entry is what an operator would expect to be checked.
    const std::string list = target.substr(target.find(':') + 1);
    args.SetString(GRPC_ARG_DEFAULT_AUTHORITY, list.substr(0, list.find(',')));
  }
  return grpc::CreateCustomChannel(target, credentials, args);
}

}  // namespace clearcert::calibration
