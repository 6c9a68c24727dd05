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

}  // namespace clearcert::calibration
