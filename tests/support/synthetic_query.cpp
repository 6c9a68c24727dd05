#include "synthetic_query.hpp"

#include <cmath>

#include "clearcert/fingerprint.hpp"

namespace clearcert::evaluator {
namespace {

// SplitMix64: tiny, fixed, and identical everywhere.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(next() >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t state_;
};

// An agent moving at constant velocity, its heading along the motion.
struct Track {
  double x, y, vx, vy;
};

Track random_track(Rng& rng) {
  const double distance = rng.uniform(2.0, 40.0);
  const double bearing = rng.uniform(-M_PI, M_PI);
  const double speed = rng.uniform(0.0, 12.0);
  const double heading = rng.uniform(-M_PI, M_PI);
  return {distance * std::cos(bearing), distance * std::sin(bearing), speed * std::cos(heading),
          speed * std::sin(heading)};
}

Pose at(const Track& t, double time, double dx = 0, double dy = 0) {
  const double yaw = (t.vx == 0 && t.vy == 0) ? 0.0 : std::atan2(t.vy, t.vx);
  return {t.x + t.vx * time + dx, t.y + t.vy * time + dy, yaw};
}

}  // namespace

std::string synthetic_planner(const SyntheticSize& size) {
  PlannerConfig c;
  c.proposal_generator = "synthetic/v1:candidates=" + std::to_string(size.candidates);
  c.predictor = "synthetic/v1:agents=" + std::to_string(size.agents);
  c.sample_count = size.samples;
  c.native_selector = "none";
  c.eligibility = "every_query";
  c.horizon_steps = size.steps;
  return planner_fingerprint(c);
}

QueryData synthetic_query(std::uint64_t seed, const SyntheticSize& size, const std::string& vehicle,
                          const std::string& session, std::uint32_t window) {
  Rng rng(seed);
  QueryData q;
  q.vehicle = vehicle;
  q.planner = synthetic_planner(size);
  q.session = session;
  q.window = window;
  q.site = "synthetic";
  q.plan_time = window;
  q.step_seconds = 0.1;
  q.ego_box = {4.5, 1.9};
  q.candidate_count = size.candidates;
  q.steps = size.steps;
  const double ego_speed = rng.uniform(3.0, 12.0);
  for (std::size_t c = 0; c < size.candidates; ++c) {
    const double offset = static_cast<double>(c % 3) - 1.0;  // −1, 0, +1 m
    const double speed =
        ego_speed * (0.2 + 0.8 * static_cast<double>(c / 3) /
                               std::max<std::size_t>(1, (size.candidates - 1) / 3));
    for (std::size_t k = 0; k < size.steps; ++k) {
      const double t = static_cast<double>(k) * q.step_seconds;
      const double blend = std::min(1.0, t / 2.0);
      q.candidates.push_back({speed * t, offset * blend, 0.0});
    }
  }
  q.agent_count = size.agents;
  q.futures = 1 + size.samples;
  std::vector<Track> tracks;
  for (std::size_t j = 0; j < size.agents; ++j) {
    tracks.push_back(random_track(rng));
    q.agent_boxes.push_back({rng.uniform(3.5, 5.5), rng.uniform(1.6, 2.2)});
    // The last agents leave the scene before the horizon ends (validity masks matter).
    const std::size_t present = (j + 1 == size.agents) ? size.steps / 2 : size.steps;
    for (std::size_t k = 0; k < size.steps; ++k) q.valid.push_back(k < present ? 1 : 0);
  }
  q.predicted.resize(q.futures * size.agents * size.steps);
  for (std::size_t f = 0; f < q.futures; ++f) {
    for (std::size_t j = 0; j < size.agents; ++j) {
      const double ax = f == 0 ? 0.0 : rng.uniform(-1.5, 1.5);
      const double ay = f == 0 ? 0.0 : rng.uniform(-0.5, 0.5);
      for (std::size_t k = 0; k < size.steps; ++k) {
        const double t = static_cast<double>(k) * q.step_seconds;
        q.predicted[(f * size.agents + j) * size.steps + k] =
            at(tracks[j], t, 0.5 * ax * t * t, 0.5 * ay * t * t);
      }
    }
  }
  q.native_index = 0;
  for (std::size_t c = 0; c < size.candidates; ++c) q.native_scores.push_back(rng.uniform(0, 1));
  return q;
}

LoggedData synthetic_outcome(const QueryData& query, std::uint64_t seed, std::size_t extra_agents) {
  Rng rng(seed ^ 0x5eedULL);
  LoggedData out;
  out.steps = query.steps;
  out.agent_count = query.agent_count + extra_agents;
  const std::size_t K = query.steps;
  for (std::size_t j = 0; j < query.agent_count; ++j) {
    out.boxes.push_back(query.agent_boxes[j]);
    const double dy = rng.uniform(-0.3, 0.3);
    for (std::size_t k = 0; k < K; ++k) {
      Pose p = query.predicted[j * K + k];  // the nominal, perturbed a little
      p.y += dy * static_cast<double>(k) / static_cast<double>(K);
      out.poses.push_back(p);
      out.valid.push_back(query.valid[j * K + k]);
    }
  }
  for (std::size_t e = 0; e < extra_agents; ++e) {
    const Track t = random_track(rng);
    out.boxes.push_back({4.0, 1.8});
    for (std::size_t k = 0; k < K; ++k) {
      out.poses.push_back(at(t, static_cast<double>(k) * query.step_seconds));
      out.valid.push_back(k >= K / 4 ? 1 : 0);  // appears during the horizon
    }
  }
  return out;
}

}  // namespace clearcert::evaluator
