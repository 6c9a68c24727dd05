// A DNS server on 127.0.0.1 (UDP, ephemeral port) that answers every A query with the same
// fixed addresses and every other query with no records: enough for gRPC's dns resolver
// (c-ares, which takes the server as the target's authority, "dns://127.0.0.1:PORT/name:port")
// to resolve one name to several replicas without touching /etc/hosts or a real resolver.
// Serves from a thread of its own until destroyed.
#pragma once

#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace clearcert::calibration::testing {

class DnsResponder {
 public:
  explicit DnsResponder(std::vector<std::string> ipv4_addresses);
  ~DnsResponder();
  DnsResponder(const DnsResponder&) = delete;
  DnsResponder& operator=(const DnsResponder&) = delete;

  int port() const { return port_; }
  int queries() const { return queries_; }

 private:
  void serve();

  std::vector<std::string> addresses_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> queries_{0};
  std::thread thread_;
};

}  // namespace clearcert::calibration::testing
