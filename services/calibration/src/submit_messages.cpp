#include "submit_messages.hpp"

namespace clearcert::calibration {

SubmitMessages::Holder::Holder(SubmitMessages& owner) : owner_(owner) {
  set_request(&request_);
  set_response(&response_);
}

std::span<ResidualRecord> SubmitMessages::Holder::records(std::size_t n) {
  if (records_.size() < n) records_.resize(n);
  return std::span(records_).first(n);
}

void SubmitMessages::Holder::Release() {
  std::unique_ptr<Holder> self(this);  // back from gRPC
  if (static_cast<std::size_t>(request_.records_size()) > owner_.kept_records_ ||
      records_.size() > owner_.kept_records_) {
    return;  // freed
  }
  request_.Clear();
  response_.Clear();
  owner_.give_back(std::move(self));
}

grpc::MessageHolder<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse>*
SubmitMessages::AllocateMessages() {
  std::unique_ptr<Holder> holder;
  {
    std::lock_guard lock(mutex_);
    if (!free_.empty()) {
      holder = std::move(free_.back());
      free_.pop_back();
    }
  }
  if (!holder) holder = std::make_unique<Holder>(*this);
  return holder.release();  // gRPC holds it until the call is done, then calls Release()
}

void SubmitMessages::give_back(std::unique_ptr<Holder> holder) {
  std::lock_guard lock(mutex_);
  if (free_.size() < kept_) free_.push_back(std::move(holder));
}

}  // namespace clearcert::calibration
