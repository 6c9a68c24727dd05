#include "watch_hub.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <map>

#include "clearcert/calibration/store.hpp"
#include "wire.hpp"

namespace clearcert::calibration {

// One WatchCalibration call. gRPC allows one write in flight and Finish once; so offers and the
// end are queued under the stream's mutex, and the next operation is started outside it (gRPC
// may run OnWriteDone in the thread that starts the write).
class WatchHub::Stream final : public WatchHub::Reactor {
 public:
  Stream(WatchHub& hub, Key key, bool accepted)
      : hub_(hub),
        key_(std::move(key)),
        start_(std::chrono::steady_clock::now()),
        accepted_(accepted) {
    if (accepted_) hub_.metrics_.watch_stream_opened();
  }
  ~Stream() override {
    if (accepted_) hub_.metrics_.watch_stream_closed();
  }
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  const Key& key() const { return key_; }
  bool resolved = false;  // read by the hub's thread at least once (that thread's field)

  // Sends `message` unless it is the version this stream sent or queued last.
  void offer(const std::shared_ptr<const v1::CalibrationVersion>& message) {
    std::unique_lock lock(mutex_);
    if (ending_ || message->version() == offered_) return;
    offered_ = message->version();
    next_ = message;
    pump(lock);
  }
  // Finishes with `status` once the write in flight is done; later ends change nothing.
  void end(const grpc::Status& status) {
    std::unique_lock lock(mutex_);
    if (ending_) return;
    ending_ = status;
    next_.reset();
    pump(lock);
  }
  bool ending() {
    std::lock_guard lock(mutex_);
    return ending_.has_value();
  }

  void OnWriteDone(bool ok) override {
    std::unique_lock lock(mutex_);
    writing_.reset();
    // The client went away: the call ends as a sync handler's would, OK (gRPC reports it to
    // nobody; the metrics count the stream as ended normally).
    if (!ok && !ending_) ending_ = grpc::Status::OK;
    pump(lock);
  }
  void OnCancel() override { end(grpc::Status::OK); }
  void OnDone() override {
    int code;
    {
      std::lock_guard lock(mutex_);
      code = ending_ ? ending_->error_code() : 0;
    }
    hub_.metrics_.rpc_done("WatchCalibration", code, std::chrono::steady_clock::now() - start_);
    hub_.release(this);  // may destroy this
  }

 private:
  // Starts the next operation, if none is in flight: the queued write, else the Finish.
  void pump(std::unique_lock<std::mutex>& lock) {
    if (writing_ || finished_) return;
    if (next_) {
      writing_ = std::move(next_);
      const v1::CalibrationVersion* message = writing_.get();
      lock.unlock();
      StartWrite(message);
    } else if (ending_) {
      finished_ = true;
      const grpc::Status status = *ending_;
      lock.unlock();
      Finish(status);
    }
  }

  WatchHub& hub_;
  const Key key_;
  const std::chrono::steady_clock::time_point start_;
  const bool accepted_;  // counted among the open streams
  std::mutex mutex_;
  std::uint64_t offered_ = 0;                              // versions start at 1
  std::shared_ptr<const v1::CalibrationVersion> writing_;  // alive until OnWriteDone
  std::shared_ptr<const v1::CalibrationVersion> next_;
  std::optional<grpc::Status> ending_;
  bool finished_ = false;
};

WatchHub::WatchHub(Resolve resolve, StatusOf status_of, CalibrationMetrics& metrics)
    : resolve_(std::move(resolve)),
      status_of_(std::move(status_of)),
      metrics_(metrics),
      thread_([this] { run(); }) {}

WatchHub::~WatchHub() { stop(); }

WatchHub::Reactor* WatchHub::open(Key key) {
  auto stream = std::make_shared<Stream>(*this, std::move(key), /*accepted=*/true);
  Reactor* reactor = adopt(stream);
  bool stopped;
  {
    std::lock_guard lock(mutex_);
    stopped = stopping_;  // else run() has yet to end the streams it holds: this one with them
    if (!stopped) fresh_.push_back(stream);
  }
  if (stopped) {
    stream->end(grpc::Status::OK);
  } else {
    wake_.notify_one();
  }
  return reactor;
}

WatchHub::Reactor* WatchHub::refuse(const grpc::Status& status) {
  auto stream = std::make_shared<Stream>(*this, Key{}, /*accepted=*/false);
  Reactor* reactor = adopt(stream);
  stream->end(status);
  return reactor;
}

WatchHub::Reactor* WatchHub::adopt(std::shared_ptr<Stream> stream) {
  Reactor* reactor = stream.get();
  std::lock_guard lock(mutex_);
  streams_.emplace(stream.get(), std::move(stream));
  return reactor;
}

void WatchHub::release(const Stream* stream) {
  std::shared_ptr<Stream> last;  // destroyed after the unlock
  std::lock_guard lock(mutex_);
  if (const auto it = streams_.find(stream); it != streams_.end()) {
    last = std::move(it->second);
    streams_.erase(it);
  }
}

void WatchHub::changed() {
  {
    std::lock_guard lock(mutex_);
    changed_ = true;
  }
  wake_.notify_one();
}

void WatchHub::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

void WatchHub::run() {
  using Clock = std::chrono::steady_clock;
  // While the store is away, open streams read again this often (and on changed(): the store
  // reports its return that way).
  constexpr auto kUnavailableRetry = std::chrono::seconds(1);
  std::optional<Clock::time_point> retry_at;
  std::unique_lock lock(mutex_);
  for (;;) {
    const auto due = [&] { return stopping_ || changed_ || !fresh_.empty(); };
    if (retry_at) {
      wake_.wait_until(lock, *retry_at, due);
    } else {
      wake_.wait(lock, due);
    }
    if (stopping_) break;
    // Every stream is read again on a change, or at the retry; else only the new ones.
    const bool all = changed_ || (retry_at && Clock::now() >= *retry_at);
    changed_ = false;
    std::map<Key, std::vector<std::shared_ptr<Stream>>> by_key;
    for (std::shared_ptr<Stream>& s : fresh_) by_key[s->key()].push_back(std::move(s));
    fresh_.clear();
    if (all) {
      for (const auto& [_, s] : streams_) {
        if (s->resolved && !s->ending()) by_key[s->key()].push_back(s);
      }
    }
    lock.unlock();

    std::optional<std::string> away;  // why streams that were served wait
    for (const auto& [key, streams] : by_key) {
      std::shared_ptr<v1::CalibrationVersion> message;
      try {
        if (const std::optional<VersionInfo> v = resolve_(key)) {
          message = std::make_shared<v1::CalibrationVersion>();
          wire::to_proto(*v, message.get());
        }
      } catch (const StoreUnavailable& e) {
        // A new stream fails, so that its client tries another replica; a served one waits.
        std::optional<grpc::Status> refused;
        for (const auto& s : streams) {
          if (s->resolved) {
            away = e.what();
            continue;
          }
          if (!refused) refused = status_of_(std::current_exception());
          s->end(*refused);
        }
        continue;
      } catch (...) {
        const grpc::Status status = status_of_(std::current_exception());
        for (const auto& s : streams) s->end(status);
        continue;
      }
      for (const auto& s : streams) {
        s->resolved = true;
        if (message) s->offer(message);
      }
    }
    // Only a pass over every stream knows whether some still wait (new streams alone do not).
    if (all) {
      if (away && !retry_at) spdlog::warn("WatchCalibration: {} (the streams wait for it)", *away);
      retry_at = away ? std::optional(Clock::now() + kUnavailableRetry) : std::nullopt;
    }
    lock.lock();
  }
  // Stopping: every stream ends OK; their OnDone releases them.
  std::vector<std::shared_ptr<Stream>> open;
  for (const auto& [_, s] : streams_) open.push_back(s);
  fresh_.clear();
  lock.unlock();
  for (const auto& s : open) s->end(grpc::Status::OK);
}

}  // namespace clearcert::calibration
