// Evaluator benchmarks (numbers in docs/benchmarks.md, section "Evaluator (bench/evaluator)"):
//   compute   — message in → certificates out (validation, one batched kernel call, selection
//               and certify for every pipeline) for the paper-size query, p50/p99;
//   latency   — planner publish → certificate received, the evaluator in another process,
//               loopback with the shared-memory transport, p50/p99;
//   sustained — 10 vehicles × 10 queries/s for a while, counting lost certificates;
//   udp       — paper-size queries at 10 Hz for --seconds with shared memory off (the path of
//               every planner on another host or of another vendor), once with the shipped
//               profile's 4 MiB socket buffers and once with the kernel's default, p50/p99/lost.
// Usage: bench_evaluator [compute|latency|sustained|udp|all] [--iterations N] [--seconds S]
// (the benchmark starts its own evaluator child: `bench_evaluator --serve DOMAIN QOS PROFILE`).
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/service.hpp"
#include "synthetic_query.hpp"

extern char** environ;

namespace {

namespace dds = eprosima::fastdds::dds;
namespace ev = clearcert::evaluator;
using Clock = std::chrono::steady_clock;
using eprosima::fastrtps::types::ReturnCode_t;

// CPU time of this thread: on a shared, loaded machine wall time mostly measures the scheduler.
double thread_cpu_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) / 1e3;
}

struct Summary {
  double p50_us, p99_us, max_us;
};

Summary summarize(std::vector<double> us) {
  std::sort(us.begin(), us.end());
  auto at = [&](double q) {
    return us[std::min(us.size() - 1,
                       static_cast<std::size_t>(q * static_cast<double>(us.size())))];
  };
  return {at(0.50), at(0.99), us.back()};
}

const std::string kShippedQos = std::string(CLEARCERT_SOURCE_DIR) + "/deploy/qos/clearcert.xml";

ev::DdsSettings settings(int domain, const std::string& qos_file = kShippedQos,
                         const std::string& profile = "clearcert_participant") {
  ev::DdsSettings s;
  s.domain_id = domain;
  s.qos_file = qos_file;
  s.participant_profile = profile;
  return s;
}

void report(const char* what, const std::vector<double>& wall, const std::vector<double>& cpu,
            std::size_t sink) {
  const Summary w = summarize(wall);
  const Summary c = summarize(cpu);
  std::printf(
      "compute  %-22s n=%zu  wall p50 %.1f us p99 %.1f us max %.1f us | thread CPU p50 %.1f us "
      "p99 %.1f us max %.1f us  (sink %zu)\n",
      what, wall.size(), w.p50_us, w.p99_us, w.max_us, c.p50_us, c.p99_us, c.max_us, sink % 2);
}

void compute(std::size_t iterations) {
  const auto pipelines = ev::make_pipelines(ev::synthetic_planner(), ev::PipelineSettings{});
  ev::CalibrationState state({}, std::chrono::seconds(60), 0.1);
  const ev::CalibrationSettings calibration;
  std::vector<clearcert::v2::PlanningQuery> messages;
  for (std::uint64_t s = 0; s < 16; ++s) messages.push_back(ev::to_message(ev::synthetic_query(s)));
  {  // the boundary alone: validation of the message and the views over it
    std::vector<double> us, cpu;
    std::size_t sink = 0;
    for (std::size_t i = 0; i < iterations; ++i) {
      const double c0 = thread_cpu_us();
      const auto t0 = Clock::now();
      const ev::QueryView q = ev::view_query(messages[i % messages.size()], ev::QueryLimits{});
      us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      cpu.push_back(thread_cpu_us() - c0);
      sink += q.steps;
    }
    report("validate+convert only", us, cpu, sink);
  }
  for (const bool all : {false, true}) {
    std::vector<double> us, cpu;
    std::size_t sink = 0;
    for (std::size_t i = 0; i < iterations + 50; ++i) {
      auto& m = messages[i % messages.size()];
      m.statistic(all ? "" : "cvar0.30");
      const double c0 = thread_cpu_us();
      const auto t0 = Clock::now();
      const ev::QueryView q = ev::view_query(m, ev::QueryLimits{});
      const auto r = ev::certify_query(q, pipelines, state, calibration, t0);
      const auto t1 = Clock::now();
      const double c1 = thread_cpu_us();
      sink += r.selections[0].selected;
      if (i >= 50) {
        us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
        cpu.push_back(c1 - c0);
      }
    }
    report(all ? "3 pipelines" : "1 pipeline (cvar0.30)", us, cpu, sink);
  }
}

// The planner side for latency and sustained runs.
class Client : public dds::DataReaderListener {
 public:
  // Counts only the certificates of `vehicle` (every client reads the whole topic).
  Client(int domain, const std::string& name, std::string vehicle,
         const ev::DdsSettings& dds_settings = {})
      : participant_(std::make_unique<ev::DdsParticipant>(
            dds_settings.qos_file.empty() ? settings(domain) : dds_settings, name)),
        vehicle_(std::move(vehicle)) {
    participant_->register_clearcert_topics();
    writer_ = participant_->writer("query");
    reader_ = participant_->reader("certificate", this);
  }
  ~Client() override { participant_->remove_reader(reader_); }

  bool wait_matched() {
    return ev::wait_for_readers(writer_, 1, std::chrono::seconds(30)) &&
           ev::wait_for_writers(reader_, 1, std::chrono::seconds(30));
  }

  void publish(clearcert::v2::PlanningQuery& q) { writer_->write(&q); }

  void on_data_available(dds::DataReader* r) override {
    clearcert::v2::Certificate c;
    dds::SampleInfo info;
    while (r->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || c.vehicle_id() != vehicle_) continue;
      const auto now = Clock::now();
      std::lock_guard lock(mutex_);
      received_[{c.vehicle_id(), c.window_id()}] = now;
      ++count_;
      cv_.notify_all();
    }
  }

  // When the certificate of (vehicle, window) arrived, if it did.
  std::optional<Clock::time_point> received(const std::string& vehicle, std::uint32_t window) {
    std::lock_guard lock(mutex_);
    const auto it = received_.find({vehicle, window});
    if (it == received_.end()) return std::nullopt;
    return it->second;
  }

  bool wait_for(const std::string& vehicle, std::uint32_t window, Clock::time_point& at,
                std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    const bool ok = cv_.wait_for(lock, timeout, [&] { return received_.count({vehicle, window}); });
    if (ok) at = received_[{vehicle, window}];
    return ok;
  }

  std::size_t count() {
    std::lock_guard lock(mutex_);
    return count_;
  }

 private:
  std::unique_ptr<ev::DdsParticipant> participant_;
  std::string vehicle_;
  dds::DataWriter* writer_;
  dds::DataReader* reader_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::pair<std::string, std::uint32_t>, Clock::time_point> received_;
  std::size_t count_ = 0;
};

struct Server {
  pid_t pid = -1;
  explicit Server(int domain, const std::string& qos_file = kShippedQos,
                  const std::string& profile = "clearcert_participant") {
    const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
    const std::string d = std::to_string(domain);
    std::vector<char*> argv{const_cast<char*>(self.c_str()),    const_cast<char*>("--serve"),
                            const_cast<char*>(d.c_str()),       const_cast<char*>(qos_file.c_str()),
                            const_cast<char*>(profile.c_str()), nullptr};
    if (posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
      throw std::runtime_error("cannot start the evaluator child");
    }
  }
  ~Server() {
    kill(pid, SIGTERM);
    int status;
    waitpid(pid, &status, 0);
  }
};

void latency(int domain, std::size_t iterations) {
  Server server(domain);
  Client client(domain, "bench-planner", "vehicle-0");
  if (!client.wait_matched()) throw std::runtime_error("no evaluator matched");
  std::vector<clearcert::v2::PlanningQuery> messages;
  for (std::uint64_t s = 0; s < 16; ++s) {
    auto m = ev::to_message(ev::synthetic_query(s));
    m.statistic("cvar0.30");
    messages.push_back(m);
  }
  std::vector<double> us;
  for (std::uint32_t i = 0; i < iterations + 50; ++i) {
    auto& m = messages[i % messages.size()];
    m.window_id(i);
    const auto t0 = Clock::now();
    client.publish(m);
    Clock::time_point t1;
    if (!client.wait_for(m.vehicle_id(), i, t1, std::chrono::seconds(5))) {
      throw std::runtime_error("certificate lost in the latency run");
    }
    if (i >= 50) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  const Summary s = summarize(us);
  std::printf(
      "latency  publish->certificate, paper-size query, other process, SHM  n=%zu  p50 %.1f us  "
      "p99 %.1f us  max %.1f us\n",
      us.size(), s.p50_us, s.p99_us, s.max_us);
}

void sustained(int domain, double seconds) {
  Server server(domain);
  constexpr int kVehicles = 10;
  constexpr double kRate = 10.0;  // per vehicle: 100 queries/s in total
  std::vector<std::unique_ptr<Client>> clients;
  for (int v = 0; v < kVehicles; ++v) {
    clients.push_back(std::make_unique<Client>(domain, "bench-vehicle-" + std::to_string(v),
                                               "vehicle-" + std::to_string(v)));
  }
  for (auto& c : clients) {
    if (!c->wait_matched()) throw std::runtime_error("no evaluator matched");
  }
  const auto per_vehicle = static_cast<std::uint32_t>(seconds * kRate);
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int v = 0; v < kVehicles; ++v) {
    threads.emplace_back([&, v] {
      auto m = ev::to_message(ev::synthetic_query(100 + v, {}, "vehicle-" + std::to_string(v)));
      for (std::uint32_t i = 0; i < per_vehicle; ++i) {
        std::this_thread::sleep_until(start + std::chrono::duration<double>(i / kRate + v * 0.01));
        m.window_id(i);
        clients[v]->publish(m);
      }
    });
  }
  for (auto& t : threads) t.join();
  const auto sent_all = Clock::now();
  // All certificates (3 pipelines per query) must arrive.
  const std::size_t expected = static_cast<std::size_t>(per_vehicle) * 3;
  std::size_t received = 0;
  while (Clock::now() - sent_all < std::chrono::seconds(10)) {
    received = 0;
    for (auto& c : clients) received += c->count();
    if (received >= expected * kVehicles) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double elapsed = std::chrono::duration<double>(sent_all - start).count();
  std::printf(
      "sustained  %d vehicles x %.0f Hz for %.1f s: %u queries sent (%.1f/s), %zu of %zu "
      "certificates received, %zu lost\n",
      kVehicles, kRate, elapsed, per_vehicle * kVehicles, per_vehicle * kVehicles / elapsed,
      received, expected * kVehicles,
      expected * kVehicles - std::min(received, expected * kVehicles));
}

// One planner on UDP only, paper-size queries at 10 Hz for `seconds`, against the evaluator
// child already serving on the same profile. Certificates still missing 10 s after the last
// query are lost. Runs in a process of its own: Fast DDS keeps one XML profile registry per
// process, and the first file loaded would win.
int udp_client(int domain, const std::string& qos_file, double seconds, const std::string& label) {
  Client client(domain, "bench-planner-udp", "vehicle-udp",
                settings(domain, qos_file, "clearcert_participant_udp"));
  if (!client.wait_matched()) throw std::runtime_error("no evaluator matched over UDP");
  auto m = ev::to_message(ev::synthetic_query(7, {}, "vehicle-udp"));
  m.statistic("cvar0.30");
  constexpr double kRate = 10.0;
  const auto n = static_cast<std::uint32_t>(seconds * kRate);
  std::vector<Clock::time_point> sent(n);
  const auto start = Clock::now();
  for (std::uint32_t i = 0; i < n; ++i) {
    std::this_thread::sleep_until(start + std::chrono::duration<double>(i / kRate));
    m.window_id(i);
    sent[i] = Clock::now();
    client.publish(m);
  }
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (client.count() < n && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::vector<double> us;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (const auto at = client.received("vehicle-udp", i)) {
      us.push_back(std::chrono::duration<double, std::micro>(*at - sent[i]).count());
    }
  }
  const Summary s = us.empty() ? Summary{0, 0, 0} : summarize(us);
  std::printf(
      "latency  publish->certificate, paper-size query, other process, UDP only, 10 Hz, %s  "
      "n=%u  answered %zu  lost %zu  p50 %.1f us  p99 %.1f us  max %.1f us\n",
      label.c_str(), n, us.size(), n - us.size(), s.p50_us, s.p99_us, s.max_us);
  std::fflush(stdout);
  return 0;
}

void run_child(const std::vector<std::string>& args) {
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::vector<char*> argv{const_cast<char*>(self.c_str())};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    throw std::runtime_error("cannot start the planner child");
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("the UDP planner child failed");
  }
}

// Side by side in one run: the shipped profile, then a copy of it without the socket buffer
// sizes (the kernel's default, net.core.rmem_default), evaluator and planner alike.
void udp(int domain, double seconds) {
  std::ifstream in(kShippedQos);
  std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* tag : {"sendBufferSize", "receiveBufferSize"}) {
    const auto open = xml.find(std::string("<") + tag + ">");
    const auto close = xml.find(std::string("</") + tag + ">", open);
    if (open == std::string::npos || close == std::string::npos) {
      throw std::runtime_error(std::string("the shipped profile sets no ") + tag);
    }
    xml.erase(open, close + std::strlen(tag) + 3 - open);
  }
  const std::string copy = "/tmp/clearcert-bench-qos-" + std::to_string(getpid()) + ".xml";
  std::ofstream(copy) << xml;
  const std::pair<std::string, std::string> runs[] = {
      {kShippedQos, "socket buffers 4 MiB (shipped profile)"},
      {copy, "kernel-default socket buffers"}};
  int d = domain;
  for (const auto& [qos, label] : runs) {
    Server server(d, qos, "clearcert_participant_udp");
    run_child({"--udp-client", std::to_string(d), qos, std::to_string(seconds), label});
    ++d;
  }
  std::filesystem::remove(copy);
}

volatile std::sig_atomic_t g_stop = 0;

int serve(int domain, const std::string& qos_file, const std::string& profile) {
  std::signal(SIGTERM, [](int) { g_stop = 1; });
  ev::EvaluatorConfig config;
  config.dds = settings(domain, qos_file, profile);
  config.calibration.enabled = false;
  config.spool.path = "/tmp/clearcert-bench-spool-" + std::to_string(getpid()) + ".sqlite";
  config.log_level = "warn";
  {
    ev::EvaluatorService service(config);
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::filesystem::remove(config.spool.path);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() == 4 && args[0] == "--serve") return serve(std::stoi(args[1]), args[2], args[3]);
  if (args.size() == 5 && args[0] == "--udp-client") {
    try {
      return udp_client(std::stoi(args[1]), args[2], std::stod(args[3]), args[4]);
    } catch (const std::exception& e) {
      std::cerr << "bench_evaluator: " << e.what() << "\n";
      return 1;
    }
  }
  std::string mode = "all";
  std::size_t iterations = 2000;
  double seconds = 20;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--iterations" && i + 1 < args.size()) {
      iterations = std::stoul(args[++i]);
    } else if (args[i] == "--seconds" && i + 1 < args.size()) {
      seconds = std::stod(args[++i]);
    } else {
      mode = args[i];
    }
  }
  const int domain = 1 + static_cast<int>(getpid() % 200);
  try {
    if (mode == "compute" || mode == "all") compute(iterations);
    if (mode == "latency" || mode == "all") latency(domain, iterations);
    if (mode == "sustained" || mode == "all") sustained(domain, seconds);
    if (mode == "udp" || mode == "all") udp(domain + 1, seconds);
  } catch (const std::exception& e) {
    std::cerr << "bench_evaluator: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
