// WatchCalibration's streams on gRPC's callback API, so that an open stream holds no thread and
// costs nothing while nothing changes. The hub's one thread resolves each watched
// (fingerprint, alias) once per change, for all of its streams: when a stream opens, and on
// changed() (a freeze or an alias move here, another replica's NOTIFY, a monitor pass). Each
// stream writes when the version it resolves to moved. A change thus costs one store read per
// watched alias, whatever the number of streams (docs/benchmarks.md, "Watchers").
//
// While the store is unavailable, a new stream ends UNAVAILABLE (its client may try another
// replica); open streams wait, read again every second and on changed(), and resume.
#pragma once

#include <grpcpp/grpcpp.h>

#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "clearcert/calibration/types.hpp"
#include "clearcert/v1/calibration.pb.h"
#include "metrics.hpp"

namespace clearcert::calibration {

class WatchHub {
 public:
  struct Key {
    std::string fingerprint;
    std::string alias;  // "latest": the fingerprint's newest version
    friend bool operator<(const Key& a, const Key& b) {
      return std::tie(a.fingerprint, a.alias) < std::tie(b.fingerprint, b.alias);
    }
  };
  // The version `key` resolves to now; nullopt while its alias is not set. Called from the
  // hub's thread only.
  using Resolve = std::function<std::optional<VersionInfo>(const Key&)>;
  // The status that ends streams whose read threw (the service's one mapping of exceptions).
  using StatusOf = std::function<grpc::Status(std::exception_ptr)>;
  using Reactor = grpc::ServerWriteReactor<v1::CalibrationVersion>;

  // `metrics` outlives the hub.
  WatchHub(Resolve resolve, StatusOf status_of, CalibrationMetrics& metrics);
  ~WatchHub();  // stop()
  WatchHub(const WatchHub&) = delete;
  WatchHub& operator=(const WatchHub&) = delete;

  // A stream of `key`: the version it resolves to, then each change of it. After stop(), one
  // that ends OK at once.
  Reactor* open(Key key);
  // A stream that ends at once with `status` (refused by authorization or validation).
  Reactor* refuse(const grpc::Status& status);
  // Something may have changed: every watched key is read again.
  void changed();
  // Ends every stream OK (a clean shutdown); idempotent.
  void stop();

 private:
  class Stream;

  void run();
  Reactor* adopt(std::shared_ptr<Stream> stream);
  // From Stream::OnDone, its last act: drops the hub's reference to it.
  void release(const Stream* stream);

  Resolve resolve_;
  StatusOf status_of_;
  CalibrationMetrics& metrics_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::unordered_map<const Stream*, std::shared_ptr<Stream>> streams_;  // until OnDone
  std::vector<std::shared_ptr<Stream>> fresh_;                          // opened, not yet resolved
  bool changed_ = false;
  bool stopping_ = false;
  std::thread thread_;  // last: starts once the rest is built
};

}  // namespace clearcert::calibration
