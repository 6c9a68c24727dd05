// The calibration service's address setting, as operators write it, turned into a gRPC target.
//
// Contract of grpc_target(addresses, option):
//   - "host:port" (one entry, a name or an IP literal, IPv6 in brackets) is returned trimmed:
//     gRPC's default dns resolver takes it, as before lists existed; a name that resolves to
//     several addresses gives one subchannel per address.
//   - "a:p,b:p,..." (several IP literals of one family; blanks around entries are dropped)
//     becomes "ipv4:a:p,b:p" or "ipv6:[a]:p,[b]:p", gRPC's own static address lists. Host names in
//     a list are refused: gRPC has no resolver for several names, and a one-off lookup here would
//     not follow replicas that move; one dns: name with an address record per replica does.
//   - a target that already names a scheme ("ipv4:", "ipv6:", "dns:", "unix:", ...) is
//     returned unchanged, after checking the port of a dns: target; an ipv4:/ipv6: list has
//     its entries checked and comes back without blanks.
//   - anything else (empty, an empty entry, a port missing, not a number or outside 1..65535,
//     IPv4 mixed with IPv6) throws clearcert::InvalidArgument(option, reason), so the error
//     names the flag or config key the list came from ("--address", "config.calibration.address").
// Pure: no lookup, no I/O.
#pragma once

#include <string>
#include <string_view>

namespace clearcert::calibration {

std::string grpc_target(std::string_view addresses, std::string_view option);

// A server's own listening address (the calibration service's `listen`, either service's
// `metrics_listen`): "HOST:PORT" or "[IPv6]:PORT", and "unix:PATH" when allow_unix; the port a
// number in [0, 65535] (0: ephemeral). gRPC and the metrics HTTP server read a larger port modulo
// 65536 ("127.0.0.1:99999" would serve on 34463), so it is refused like anything malformed:
// clearcert::InvalidArgument(field, reason).
void check_listen_address(std::string_view listen, std::string_view field, bool allow_unix);

}  // namespace clearcert::calibration
