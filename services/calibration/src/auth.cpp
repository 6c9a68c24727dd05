#include "auth.hpp"

#include <spdlog/spdlog.h>

namespace clearcert::calibration {

Authorizer::Authorizer(const std::vector<TokenEntry>& tokens) {
  for (const TokenEntry& t : tokens) by_hash_.emplace(t.sha256, t);
}

grpc::Status Authorizer::check(const grpc::ServerContextBase& context, Role role,
                               const char* rpc) const {
  const auto& metadata = context.client_metadata();
  const auto it = metadata.find("authorization");
  constexpr std::string_view kBearer = "Bearer ";
  if (it == metadata.end()) {
    return {grpc::StatusCode::UNAUTHENTICATED, "missing \"authorization: Bearer <token>\""};
  }
  const std::string_view value(it->second.data(), it->second.size());
  if (value.substr(0, kBearer.size()) != kBearer) {
    return {grpc::StatusCode::UNAUTHENTICATED, "authorization must be \"Bearer <token>\""};
  }
  const auto entry = by_hash_.find(token_hash(std::string(value.substr(kBearer.size()))));
  if (entry == by_hash_.end()) {
    return {grpc::StatusCode::UNAUTHENTICATED, "unknown token"};
  }
  if (role == Role::kOperator && entry->second.role != Role::kOperator) {
    spdlog::warn("{}: token \"{}\" (vehicle) denied", rpc, entry->second.name);
    return {grpc::StatusCode::PERMISSION_DENIED,
            std::string(rpc) + " needs the operator role; this token has the vehicle role"};
  }
  return grpc::Status::OK;
}

}  // namespace clearcert::calibration
