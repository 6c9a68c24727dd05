// Bearer-token authorization: "authorization: Bearer <token>" metadata, the token's SHA-256
// looked up in the configured table. Missing or unknown token ⇒ UNAUTHENTICATED; a vehicle
// token on an operator RPC ⇒ PERMISSION_DENIED. An operator may do everything a vehicle may.
#pragma once

#include <grpcpp/grpcpp.h>

#include <string>
#include <unordered_map>
#include <vector>

#include "clearcert/calibration/config.hpp"

namespace clearcert::calibration {

class Authorizer {
 public:
  explicit Authorizer(const std::vector<TokenEntry>& tokens);
  // OK, UNAUTHENTICATED or PERMISSION_DENIED for an RPC that needs `role`.
  grpc::Status check(const grpc::ServerContextBase& context, Role role, const char* rpc) const;

 private:
  std::unordered_map<std::string, TokenEntry> by_hash_;
};

}  // namespace clearcert::calibration
