// The gRPC channel of a calibration Client: the address list as a target (address_list.hpp),
// TLS or plaintext, message-size limits, and the default service config that spreads calls
// over the replicas and retries UNAVAILABLE on another one. channel.cpp says what is retried
// and why that is safe.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "clearcert/calibration/client.hpp"

namespace clearcert::calibration {

// Throws clearcert::InvalidArgument(options.address_option, ...) for a bad address list.
std::shared_ptr<grpc::Channel> make_channel(const ConnectOptions& options);

}  // namespace clearcert::calibration
