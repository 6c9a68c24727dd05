#include "clearcert/calibration/address_list.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <charconv>
#include <vector>

#include "clearcert/error.hpp"

namespace clearcert::calibration {
namespace {

enum class HostKind { kName, kIpv4, kIpv6 };

struct Entry {
  std::string host;  // without brackets
  std::string port;
  HostKind kind = HostKind::kName;
};

bool is_ip(const std::string& host, int family) {
  unsigned char buffer[16];
  return inet_pton(family, host.c_str(), buffer) == 1;
}

std::string_view trim(std::string_view s) {
  const std::size_t first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t") - first + 1);
}

// Entries without the blanks an operator may type after a comma.
std::vector<std::string_view> split(std::string_view list) {
  std::vector<std::string_view> out;
  for (std::size_t start = 0;;) {
    const std::size_t comma = list.find(',', start);
    out.push_back(trim(list.substr(start, comma - start)));
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

// "ipv4:a:p,b:p" or "ipv6:[a]:p,[b]:p".
std::string static_target(const std::vector<Entry>& entries, HostKind kind) {
  std::string target = kind == HostKind::kIpv6 ? "ipv6:" : "ipv4:";
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (i > 0) target.push_back(',');
    if (kind == HostKind::kIpv6) {
      target.append("[").append(entries[i].host).append("]");
    } else {
      target.append(entries[i].host);
    }
    target.append(":").append(entries[i].port);
  }
  return target;
}

// "host:port" or "[v6]:port"; `what` says which entry, for the error.
Entry parse_entry(std::string_view text, std::string_view option, const std::string& what) {
  const std::string field(option);
  require(!text.empty(), field, what + " is empty");
  Entry e;
  std::string_view rest;
  if (text.front() == '[') {
    const std::size_t close = text.find(']');
    require(close != std::string_view::npos, field, what + " has '[' without ']'");
    e.host = std::string(text.substr(1, close - 1));
    require(is_ip(e.host, AF_INET6), field, what + ": [" + e.host + "] is not an IPv6 address");
    e.kind = HostKind::kIpv6;
    rest = text.substr(close + 1);
  } else {
    const std::size_t colon = text.rfind(':');
    require(colon != std::string_view::npos, field,
            what + " (" + std::string(text) + ") has no port: write host:port");
    require(text.find(':') == colon, field,
            what + " (" + std::string(text) + ") has several ':'; write IPv6 as [addr]:port");
    e.host = std::string(text.substr(0, colon));
    require(!e.host.empty(), field, what + " has no host");
    e.kind = is_ip(e.host, AF_INET) ? HostKind::kIpv4 : HostKind::kName;
    rest = text.substr(colon);
  }
  require(!rest.empty() && rest.front() == ':', field,
          what + " (" + std::string(text) + ") has no port: write host:port");
  e.port = std::string(rest.substr(1));
  int port = 0;
  const auto [end, ec] = std::from_chars(e.port.data(), e.port.data() + e.port.size(), port);
  require(!e.port.empty() && ec == std::errc() && end == e.port.data() + e.port.size() &&
              port >= 1 && port <= 65535,
          field, what + ": port '" + e.port + "' is not a number in 1..65535");
  return e;
}

std::string entry_name(std::size_t i, std::size_t n) {
  if (n == 1) return "the address";
  std::string s = "entry ";
  s.append(std::to_string(i + 1));
  return s;
}

std::vector<Entry> parse_list(std::string_view list, std::string_view option) {
  const std::vector<std::string_view> parts = split(list);
  std::vector<Entry> out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    out.push_back(parse_entry(parts[i], option, entry_name(i, parts.size())));
  }
  return out;
}

// An ipv4:/ipv6: list, every entry of `kind`.
std::string checked_static(std::string_view target, std::string_view scheme, HostKind kind,
                           std::string_view option) {
  const std::vector<Entry> entries = parse_list(target.substr(scheme.size()), option);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    require(entries[i].kind == kind, std::string(option),
            entry_name(i, entries.size()) + " (" + entries[i].host + ") is not an " +
                (kind == HostKind::kIpv4 ? "IPv4" : "IPv6") + " address, as " +
                std::string(scheme) + " needs");
  }
  return static_target(entries, kind);
}

// dns:[//authority/]host:port — one name; its address records are the replicas.
std::string checked_dns(std::string_view target, std::string_view option) {
  std::string_view name = target.substr(4);
  if (name.substr(0, 2) == "//") {
    const std::size_t slash = name.find('/', 2);
    require(slash != std::string_view::npos, std::string(option),
            "dns://authority/host:port needs the '/' after the authority");
    name = name.substr(slash + 1);
  }
  require(name.find(',') == std::string_view::npos, std::string(option),
          "a dns: target is one name; give its replicas as address records, or list addresses");
  parse_entry(name, option, "the dns: name");
  return std::string(target);
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

}  // namespace

std::string grpc_target(std::string_view addresses, std::string_view option) {
  require(!addresses.empty(), option, "must not be empty");
  if (starts_with(addresses, "ipv4:")) {
    return checked_static(addresses, "ipv4:", HostKind::kIpv4, option);
  }
  if (starts_with(addresses, "ipv6:")) {
    return checked_static(addresses, "ipv6:", HostKind::kIpv6, option);
  }
  if (starts_with(addresses, "dns:")) return checked_dns(addresses, option);
  for (std::string_view scheme : {"unix:", "unix-abstract:", "vsock:", "xds:"}) {
    if (starts_with(addresses, scheme)) return std::string(addresses);
  }

  const std::vector<Entry> entries = parse_list(addresses, option);
  if (entries.size() == 1) return std::string(trim(addresses));
  const HostKind kind = entries.front().kind;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    require(entries[i].kind != HostKind::kName, std::string(option),
            entry_name(i, entries.size()) + " (" + entries[i].host +
                ") is a host name: a list takes IP addresses; for names use one dns: name "
                "with an address record per replica (dns:///calibration.fleet:50051)");
    require(entries[i].kind == kind, std::string(option),
            "mixes IPv4 and IPv6 addresses; list one family (or use one dns: name)");
  }
  return static_target(entries, kind);
}

void check_listen_address(std::string_view listen, std::string_view field, bool allow_unix) {
  const std::string at(field);
  if (listen.starts_with("unix:")) {
    require(allow_unix, at, "must be HOST:PORT (TCP)");
    require(listen.size() > 5, at, "unix: needs a socket path");
    return;
  }
  std::size_t colon = listen.rfind(':');
  if (listen.starts_with("[")) {  // "[::1]" has colons but no port: the port's follows ']'
    const std::size_t close = listen.find("]:");
    colon = close == std::string_view::npos ? std::string_view::npos : close + 1;
  }
  require(colon != std::string_view::npos && colon > 0, at,
          std::string(allow_unix ? "must be HOST:PORT, [IPv6]:PORT or unix:PATH, got \""
                                 : "must be HOST:PORT or [IPv6]:PORT, got \"")
              .append(listen)
              .append("\""));
  // An unbracketed IPv6 address is ambiguous: "::1" read as host ":" and port 1, and gRPC
  // then served [::1]:443.
  const std::string_view host = listen.substr(0, colon);
  require(host.front() == '[' ? host.size() > 2 && host.back() == ']'
                              : host.find_first_of(":[]") == std::string_view::npos,
          at,
          std::string(1, '"')
              .append(host)
              .append("\" is not a host: write IPv6 as [ADDRESS]:PORT, got \"")
              .append(listen)
              .append("\""));
  const std::string port(listen.substr(colon + 1));
  require(!port.empty() && port.size() <= 5 &&
              std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; }),
          at, "port \"" + port + "\" is not a number in [0, 65535]");
  require(std::stoi(port) <= 65535, at, "port " + port + " is out of range [0, 65535]");
}

}  // namespace clearcert::calibration
