// SubmitResiduals' gRPC message allocator. A call gets the request and response of an earlier
// call, cleared, with that call's records buffer: protobuf's Clear() keeps a message's repeated
// elements and their strings' buffers, the next parse writes into them, and the handler swaps
// each record's strings with the parsed ones (wire::swap_from_proto) instead of copying them.
// A steady stream of batches then parses and converts without allocating (docs/benchmarks.md,
// "Batches in reused messages"). Holders of batches over `kept_records` records are freed
// rather than kept, so that one large batch does not stay in memory. Thread-safe; it must
// outlive the server it is registered with.
#pragma once

#include <grpcpp/support/message_allocator.h>

#include <cstddef>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "clearcert/calibration/types.hpp"
#include "clearcert/v1/calibration.pb.h"

namespace clearcert::calibration {

class SubmitMessages final
    : public grpc::MessageAllocator<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse> {
 public:
  class Holder final
      : public grpc::MessageHolder<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse> {
   public:
    explicit Holder(SubmitMessages& owner);
    // The first `n` records of the buffer, grown to `n` if need be. Records past `n` keep
    // their strings for later calls.
    std::span<ResidualRecord> records(std::size_t n);
    void Release() override;

   private:
    SubmitMessages& owner_;
    v1::SubmitResidualsRequest request_;
    v1::SubmitResidualsResponse response_;
    std::vector<ResidualRecord> records_;
  };

  // `kept`: the holders kept for reuse; `kept_records`: the largest batch a kept holder held.
  explicit SubmitMessages(std::size_t kept = 8, std::size_t kept_records = 10'000)
      : kept_(kept), kept_records_(kept_records) {}

  grpc::MessageHolder<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse>* AllocateMessages()
      override;

  // The holder of a call, from CallbackServerContext::GetRpcAllocatorState().
  static Holder& holder_of(void* allocator_state) { return *static_cast<Holder*>(allocator_state); }

 private:
  void give_back(std::unique_ptr<Holder> holder);

  const std::size_t kept_;
  const std::size_t kept_records_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Holder>> free_;
};

}  // namespace clearcert::calibration
