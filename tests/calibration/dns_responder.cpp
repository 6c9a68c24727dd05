#include "dns_responder.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <stdexcept>

namespace clearcert::calibration::testing {

DnsResponder::DnsResponder(std::vector<std::string> ipv4_addresses)
    : addresses_(std::move(ipv4_addresses)) {
  fd_ = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof address;
  if (fd_ < 0 || bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
      getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    if (fd_ >= 0) close(fd_);
    throw std::runtime_error("dns responder: cannot bind 127.0.0.1:0/udp");
  }
  port_ = ntohs(address.sin_port);
  thread_ = std::thread([this] { serve(); });
}

DnsResponder::~DnsResponder() {
  stop_ = true;
  thread_.join();
  close(fd_);
}

void DnsResponder::serve() {
  while (!stop_) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 50) <= 0) continue;  // wakes to see stop_
    unsigned char query[512];
    sockaddr_in from{};
    socklen_t from_length = sizeof from;
    const ssize_t n =
        recvfrom(fd_, query, sizeof query, 0, reinterpret_cast<sockaddr*>(&from), &from_length);
    if (n < 12) continue;
    // The question: labels up to the root's zero byte, then QTYPE and QCLASS.
    std::size_t end = 12;
    while (end < static_cast<std::size_t>(n) && query[end] != 0) end += query[end] + 1u;
    if (end + 5 > static_cast<std::size_t>(n)) continue;
    const int type = (query[end + 1] << 8) | query[end + 2];
    end += 5;
    ++queries_;
    std::vector<unsigned char> reply(query, query + end);
    reply[2] = 0x81;  // a response, recursion desired (copied) and available, NOERROR
    reply[3] = 0x80;
    const std::size_t answers = type == 1 ? addresses_.size() : 0;  // A only
    reply[6] = 0;
    reply[7] = static_cast<unsigned char>(answers);
    for (int i = 8; i < 12; ++i) reply[i] = 0;  // no authority or additional records
    for (std::size_t i = 0; i < answers; ++i) {
      in_addr ip{};
      inet_pton(AF_INET, addresses_[i].c_str(), &ip);
      const unsigned char* b = reinterpret_cast<const unsigned char*>(&ip.s_addr);
      // Name: a pointer to the question's; type A, class IN, TTL 5 s, 4 bytes of address.
      const unsigned char record[] = {0xc0, 0x0c, 0, 1, 0,    1,    0,    0,
                                      0,    5,    0, 4, b[0], b[1], b[2], b[3]};
      reply.insert(reply.end(), record, record + sizeof record);
    }
    sendto(fd_, reply.data(), reply.size(), 0, reinterpret_cast<sockaddr*>(&from), from_length);
  }
}

}  // namespace clearcert::calibration::testing
