// A gRPC message allocator for a callback unary method: each call's request and response live
// on a protobuf arena. A SubmitResiduals record and its six string objects then take no
// allocation of their own (seven mallocs and frees a record without it; the buffers of strings
// longer than 15 bytes still come from malloc: docs/benchmarks.md, "Batches parsed on an
// arena"). A released holder keeps its first block and goes back to a short free list, so a
// steady stream of batches that fit in `block_bytes` takes no new arena blocks.
// Thread-safe; it must outlive the server it is registered with.
#pragma once

#include <google/protobuf/arena.h>
#include <grpcpp/support/message_allocator.h>

#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

namespace clearcert::calibration {

template <typename Request, typename Response>
class ArenaMessages final : public grpc::MessageAllocator<Request, Response> {
 public:
  // `block_bytes`: each holder's first arena block; `kept`: the holders kept for reuse.
  explicit ArenaMessages(std::size_t block_bytes = 512 * 1024, std::size_t kept = 8)
      : block_bytes_(block_bytes), kept_(kept) {}

  grpc::MessageHolder<Request, Response>* AllocateMessages() override {
    std::unique_ptr<Holder> holder;
    {
      std::lock_guard lock(mutex_);
      if (!free_.empty()) {
        holder = std::move(free_.back());
        free_.pop_back();
      }
    }
    if (!holder) holder = std::make_unique<Holder>(*this, block_bytes_);
    holder->start();
    return holder.release();  // gRPC holds it until the call is done, then calls Release()
  }

 private:
  class Holder final : public grpc::MessageHolder<Request, Response> {
   public:
    Holder(ArenaMessages& owner, std::size_t block_bytes)
        : owner_(owner),
          block_(std::make_unique<char[]>(block_bytes)),
          arena_(options(block_.get(), block_bytes)) {}

    void start() {
      this->set_request(google::protobuf::Arena::CreateMessage<Request>(&arena_));
      this->set_response(google::protobuf::Arena::CreateMessage<Response>(&arena_));
    }

    void Release() override {
      std::unique_ptr<Holder> self(this);  // back from gRPC
      arena_.Reset();                      // frees every block but the first, which is ours
      owner_.give_back(std::move(self));
    }

   private:
    static google::protobuf::ArenaOptions options(char* block, std::size_t bytes) {
      google::protobuf::ArenaOptions o;
      o.initial_block = block;
      o.initial_block_size = bytes;
      o.max_block_size = 1 << 20;
      return o;
    }

    ArenaMessages& owner_;
    std::unique_ptr<char[]> block_;  // before arena_: the arena's first block outlives it
    google::protobuf::Arena arena_;
  };

  void give_back(std::unique_ptr<Holder> holder) {
    std::lock_guard lock(mutex_);
    if (free_.size() < kept_) free_.push_back(std::move(holder));
  }

  const std::size_t block_bytes_;
  const std::size_t kept_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Holder>> free_;
};

}  // namespace clearcert::calibration
