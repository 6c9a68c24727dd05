#include "clearcert/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "clearcert/error.hpp"
#include "pack.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool present(const AgentFutures& a, std::size_t j, std::size_t k) {
  return a.valid.empty() || a.valid[j * a.steps + k] != 0;
}

// validate(AgentFutures) without the per-pose checks.
void validate_shape(const AgentFutures& a) {
  require(a.futures > 0, "futures", "must not be empty");
  require(a.poses.size() == a.futures * a.agents * a.steps, "agents.poses",
          "must hold futures x agents x steps poses");
  require(a.boxes.size() == a.agents, "agents.boxes", "must hold one box per agent");
  require(a.valid.empty() || a.valid.size() == a.agents * a.steps, "agents.valid",
          "must be empty or hold agents x steps flags");
  for (std::size_t j = 0; j < a.agents; ++j) {
    validate_box(a.boxes[j], "agents[" + std::to_string(j) + "].box");
  }
}

void validate_single(std::span<const Pose> ego, const Box& ego_box, const AgentFutures& agents) {
  validate(EgoCandidates{1, ego.size(), ego, ego_box});
  validate(agents);
  require(agents.futures == 1, "agents.futures", "must be 1 for a single trajectory");
  require(agents.steps == ego.size(), "agents.steps", "must equal the ego trajectory's steps");
}

// min over valid (j, k) of pair(ego[k], agent j at k, box j), for F = 1.
template <class PairMargin>
double min_over_pairs(std::span<const Pose> ego, const AgentFutures& agents, PairMargin pair) {
  double best = kInf;
  for (std::size_t j = 0; j < agents.agents; ++j) {
    for (std::size_t k = 0; k < ego.size(); ++k) {
      if (!present(agents, j, k)) continue;
      best = std::min(best, pair(ego[k], agents.poses[j * agents.steps + k], agents.boxes[j]));
    }
  }
  return best;
}

// The batched kernel's working copy of a query: structure of arrays with the steps padded
// to whole packs, and the trigonometry done once per pose rather than once per pair.
template <class T>
struct Lanes {
  std::vector<T> x, y, cos, sin;
  void resize(std::size_t n) {
    x.assign(n, 0);
    y.assign(n, 0);
    cos.assign(n, 1);
    sin.assign(n, 0);
  }
};
using PoseLanes = Lanes<double>;

struct KernelInput {
  std::size_t candidates, futures, agents, steps, padded_steps;
  PoseLanes ego;               // [candidate][padded step]
  PoseLanes agent;             // [agent][padded step], one future at a time
  std::vector<double> absent;  // [agent][padded step]: 0 if present, +∞ if absent or padding
  std::vector<double> half_length, half_width;  // L_B/2, W_B/2 per agent
  double ego_reach_s, ego_reach_d;              // R_A,s + μ_s, R_A,d + μ_d
  // The single-precision copy for the pruning pass, centred on the first ego pose, and the
  // bound on its error in h_sat for the current future (0: the pass is off).
  Lanes<float> ego_f, agent_f;
  std::vector<float> absent_f, half_length_f, half_width_f;
  double origin_x = 0, origin_y = 0, ego_extent = 0;
  double float_error = 0;
  double alpha, slack;  // α and log 2/α = max(h_sat − h_c)
};

// Whether any lane of a comparison result is set: the mask, seen as 64-bit words, OR-folded
// in halves (log2 steps in registers rather than a chain over the lanes).
template <class Bits>
bool any_lane(const Bits& mask) {
  constexpr std::size_t kWords = sizeof(Bits) / 8;
  using Words = detail::PackBits<kWords>;
  Words w;
  std::memcpy(&w, &mask, sizeof w);
  if constexpr (kWords == 8) {
    w |= __builtin_shufflevector(w, w, 4, 5, 6, 7, 0, 1, 2, 3);
    w |= __builtin_shufflevector(w, w, 2, 3, 0, 1, 6, 7, 4, 5);
    w |= __builtin_shufflevector(w, w, 1, 0, 3, 2, 5, 4, 7, 6);
  } else if constexpr (kWords == 4) {
    w |= __builtin_shufflevector(w, w, 2, 3, 0, 1);
    w |= __builtin_shufflevector(w, w, 1, 0, 3, 2);
  } else {
    w |= __builtin_shufflevector(w, w, 1, 0);
  }
  return w[0] != 0;
}

// Replaces every yaw (held in `sin`) by its sine and fills `cos`, a pack at a time; writes
// the single-precision copy, shifted by the origin so that its coordinates are small, and
// the largest |coordinate| over the present lanes (absent[i] == 0). Returns whether every x, y
// and yaw is finite (x − x is 0 exactly for finite x).
template <std::size_t W>
[[gnu::always_inline]] inline bool prepare_lanes(PoseLanes& lanes, const double* absent,
                                                 double origin_x, double origin_y,
                                                 Lanes<float>& single, double& extent) {
  using Pack = detail::Pack<W>;
  using FloatPack = detail::PackOf<float, W>;
  const std::size_t n = lanes.x.size();
  if (single.x.size() != n) single.resize(n);
  Pack finite_check = Pack{}, largest = Pack{};
  for (std::size_t i = 0; i < n; i += W) {
    Pack x, y, yaw, s, c, gone;
    detail::load(x, &lanes.x[i]);
    detail::load(y, &lanes.y[i]);
    detail::load(yaw, &lanes.sin[i]);
    detail::load(gone, absent + i);
    finite_check += (x - x) + (y - y) + (yaw - yaw);
    detail::sincos_pack<W>(yaw, s, c);
    Pack magnitude = yaw;
    detail::abs_of<W>(magnitude);
    if (any_lane(magnitude > detail::kPackTrigLimit)) {  // rare: beyond the packed range
      for (std::size_t l = 0; l < W; ++l) {
        if (!(magnitude[l] > detail::kPackTrigLimit)) continue;
        s[l] = std::sin(yaw[l]);
        c[l] = std::cos(yaw[l]);
      }
    }
    detail::store(&lanes.sin[i], s);
    detail::store(&lanes.cos[i], c);
    x -= origin_x;
    y -= origin_y;
    // Keep the conversion in float range; beyond 1e6 m the single-precision pass is off anyway.
    const Pack limit = Pack{} + 1e30, low = -limit;
    x = x > limit ? limit : (x < low ? low : x);
    y = y > limit ? limit : (y < low ? low : y);
    detail::store(&single.x[i], __builtin_convertvector(x, FloatPack));
    detail::store(&single.y[i], __builtin_convertvector(y, FloatPack));
    detail::store(&single.cos[i], __builtin_convertvector(c, FloatPack));
    detail::store(&single.sin[i], __builtin_convertvector(s, FloatPack));
    detail::abs_of<W>(x);
    detail::abs_of<W>(y);
    Pack reach = x > y ? x : y;
    reach = gone == 0.0 ? reach : Pack{};  // absent lanes do not count
    largest = reach > largest ? reach : largest;
  }
  extent = 0;
  bool finite = true;
  for (std::size_t l = 0; l < W; ++l) {
    finite &= finite_check[l] == 0;
    extent = std::max(extent, largest[l]);
  }
  return finite;
}

// Copies poses (rows of `steps`) into lanes with rows padded to `padded` steps, then
// prepare() adds cos, sin and the single-precision copy. `valid` is empty or holds
// [row][step] flags; absent poses become the neutral pose (0, 0, 0), whatever the caller left
// there. Returns whether every present pose is finite, so that validating the futures costs
// no extra pass over them.
using PrepareFn = bool (*)(PoseLanes&, const double*, double, double, Lanes<float>&, double&);
bool fill_lanes(std::span<const Pose> poses, std::size_t steps, std::size_t padded,
                std::span<const std::uint8_t> valid, const double* absent, double origin_x,
                double origin_y, PrepareFn prepare, PoseLanes& lanes, Lanes<float>& single,
                double& extent) {
  const std::size_t rows = steps == 0 ? 0 : poses.size() / steps;
  if (lanes.x.size() != rows * padded) lanes.resize(rows * padded);  // padding stays neutral
  double* __restrict x = lanes.x.data();
  double* __restrict y = lanes.y.data();
  double* __restrict yaw = lanes.sin.data();  // prepare() turns it into (cos, sin)
  for (std::size_t r = 0; r < rows; ++r) {
    const Pose* row = &poses[r * steps];
    const std::size_t base = r * padded;
    for (std::size_t k = 0; k < steps; ++k) {
      x[base + k] = row[k].x;
      y[base + k] = row[k].y;
      yaw[base + k] = row[k].yaw;
    }
    if (valid.empty()) continue;
    for (std::size_t k = 0; k < steps; ++k) {
      if (valid[r * steps + k]) continue;
      x[base + k] = y[base + k] = yaw[base + k] = 0.0;
    }
  }
  return prepare(lanes, absent, origin_x, origin_y, single, extent);
}

// Scratch space of one (candidate, future): each agent's lowest h_sat in single precision and
// per pack lane in double, and the exact gaps and h_sat per [agent][padded step].
struct Scratch {
  std::vector<float> lowest_f;
  std::vector<double> lowest_sat, h_s, h_d, h_sat;
  explicit Scratch(const KernelInput& in)
      : lowest_f(in.agents * detail::kRowAlign, 0.0f),
        lowest_sat(in.agents * detail::kRowAlign),
        h_s(in.agents * in.padded_steps),
        h_d(in.agents * in.padded_steps),
        h_sat(in.agents * in.padded_steps) {}
};

// One candidate's and one agent's rows of the kernel input, as plain pointers so that the hot
// loop keeps them in registers (the packed stores may alias anything, so the compiler would
// otherwise reload them from the vectors for every agent).
template <class T>
struct PairRows {
  const T *ego_x, *ego_y, *ego_cos, *ego_sin;
  const T *agent_x, *agent_y, *agent_cos, *agent_sin, *absent;
  T half_length, half_width;   // L_B/2, W_B/2
  T ego_reach_s, ego_reach_d;  // R_A,s + μ_s, R_A,d + μ_d

  PairRows(const Lanes<T>& ego, const Lanes<T>& agent, const std::vector<T>& absent_flags,
           const std::vector<T>& half_lengths, const std::vector<T>& half_widths,
           const KernelInput& in, std::size_t c)
      : ego_x(&ego.x[c * in.padded_steps]),
        ego_y(&ego.y[c * in.padded_steps]),
        ego_cos(&ego.cos[c * in.padded_steps]),
        ego_sin(&ego.sin[c * in.padded_steps]),
        agent_x(agent.x.data()),
        agent_y(agent.y.data()),
        agent_cos(agent.cos.data()),
        agent_sin(agent.sin.data()),
        absent(absent_flags.data()),
        half_length(0),
        half_width(0),
        ego_reach_s(static_cast<T>(in.ego_reach_s)),
        ego_reach_d(static_cast<T>(in.ego_reach_d)),
        stride_(static_cast<std::ptrdiff_t>(in.padded_steps)),
        half_lengths_(half_lengths.data()),
        half_widths_(half_widths.data()),
        agent_(0) {}

  void select_agent(std::size_t j) {
    const std::ptrdiff_t step = (static_cast<std::ptrdiff_t>(j) - agent_) * stride_;
    agent_x += step;
    agent_y += step;
    agent_cos += step;
    agent_sin += step;
    absent += step;
    half_length = half_lengths_[j];
    half_width = half_widths_[j];
    agent_ = static_cast<std::ptrdiff_t>(j);
  }

 private:
  std::ptrdiff_t stride_;
  const T *half_lengths_, *half_widths_;
  std::ptrdiff_t agent_;
};

// The axis gaps of eq. (1) at steps k … k+W−1, and h_sat there (+∞ where the agent is absent).
// (Packs travel by reference: by value their calling convention would differ per instruction
// set.)
template <class T, std::size_t W>
[[gnu::always_inline]] inline void pack_gaps(const PairRows<T>& r, std::size_t k,
                                             detail::PackOf<T, W>& gap_s,
                                             detail::PackOf<T, W>& gap_d,
                                             detail::PackOf<T, W>& sat) {
  using detail::load;
  using Pack = detail::PackOf<T, W>;
  Pack a_x, a_y, a_c, a_s, e_x, e_y, e_c, e_s, absent;
  load(a_x, r.agent_x + k);
  load(a_y, r.agent_y + k);
  load(a_c, r.agent_cos + k);
  load(a_s, r.agent_sin + k);
  load(e_x, r.ego_x + k);
  load(e_y, r.ego_y + k);
  load(e_c, r.ego_cos + k);
  load(e_s, r.ego_sin + k);
  load(absent, r.absent + k);
  // Δp on the ego axes, and |cos Δψ|, |sin Δψ| from the two rotations.
  const Pack dx = a_x - e_x;
  const Pack dy = a_y - e_y;
  Pack u_s = dx * e_c + dy * e_s;
  Pack u_d = dy * e_c - dx * e_s;
  Pack cos_rel = a_c * e_c + a_s * e_s;
  Pack sin_rel = a_s * e_c - a_c * e_s;
  detail::abs_of<T, W>(u_s);
  detail::abs_of<T, W>(u_d);
  detail::abs_of<T, W>(cos_rel);
  detail::abs_of<T, W>(sin_rel);
  // h_r = |Δpᵀe_r| − (R_A,r + μ_r + R_B,r)
  gap_s = u_s - (r.ego_reach_s + r.half_length * cos_rel + r.half_width * sin_rel);
  gap_d = u_d - (r.ego_reach_d + r.half_length * sin_rel + r.half_width * cos_rel);
  sat = (gap_s > gap_d ? gap_s : gap_d) + absent;
}

// min over valid (agent, step) of h_c for candidate c against the future in `in.agent`.
//
// Pass 0 (single precision) drops the agents that are certainly too far to matter, pass 1
// computes the exact gaps of the others, and pass 2 takes the log/exp only where it can
// matter: since h_sat − log2/α ≤ h_c ≤ h_sat (smooth_margin keeps both in floating point), a
// pair whose h_sat − log2/α is not below the best h_c so far cannot lower it. Starting from
// the pair of lowest h_sat, only packs of steps with a pair below best + log2/α are searched.
// The result is exactly the minimum of smooth_margin over every valid pair's gaps.
template <std::size_t W>
[[gnu::always_inline]] inline double min_certified_margin(const KernelInput& in, std::size_t c,
                                                          Scratch& scratch) {
  using Pack = detail::Pack<W>;
  double* lowest_sat = scratch.lowest_sat.data();  // [agent][lane]
  double* h_s = scratch.h_s.data();
  double* h_d = scratch.h_d.data();
  double* h_sat = scratch.h_sat.data();
  float* lowest_f = scratch.lowest_f.data();

  // Pass 0, in single precision at twice the lanes: each agent's lowest h_sat to within
  // ±float_error. An agent whose lowest h_sat is certainly above the lowest of all plus
  // log2/α cannot hold a pair with h_c below the final minimum (h_c ≥ h_sat − log2/α), so
  // the exact passes skip it; usually only one or two agents remain.
  using FloatPack = detail::PackOf<float, 2 * W>;
  float keep_below = std::numeric_limits<float>::infinity();  // agents entirely ≥ it skip
  if (in.float_error > 0) {
    PairRows<float> rows(in.ego_f, in.agent_f, in.absent_f, in.half_length_f, in.half_width_f, in,
                         c);
    FloatPack overall = FloatPack{} + std::numeric_limits<float>::infinity();
    for (std::size_t j = 0; j < in.agents; ++j) {
      rows.select_agent(j);
      FloatPack lowest = FloatPack{} + std::numeric_limits<float>::infinity(), gap_s, gap_d, sat;
      for (std::size_t k = 0; k < in.padded_steps; k += 2 * W) {
        pack_gaps<float, 2 * W>(rows, k, gap_s, gap_d, sat);
        lowest = sat < lowest ? sat : lowest;
      }
      detail::store(lowest_f + j * 2 * W, lowest);
      overall = lowest < overall ? lowest : overall;
    }
    double nearest = kInf;
    for (std::size_t l = 0; l < 2 * W; ++l) nearest = std::min(nearest, double{overall[l]});
    if (nearest == kInf) return kInf;  // no valid pair
    // Rounded up to a float, so that "every lane ≥ keep_below" implies the double bound.
    const double bound = nearest + 2 * in.float_error + in.slack;
    keep_below = static_cast<float>(bound);
    if (double{keep_below} < bound) {
      keep_below = std::nextafter(keep_below, std::numeric_limits<float>::infinity());
    }
  }

  // Pass 1: the exact gaps of the remaining agents, kept for pass 2 (so that both passes see
  // the very same numbers), and each agent's lowest h_sat per lane. `owner` records, per
  // lane, the first agent that holds the lowest h_sat there.
  using Bits = detail::PackBits<W>;
  PairRows<double> rows(in.ego, in.agent, in.absent, in.half_length, in.half_width, in, c);
  Pack overall = Pack{} + kInf;
  Bits owner = Bits{};
  for (std::size_t j = 0; j < in.agents; ++j) {
    FloatPack lowest_single;
    detail::load(lowest_single, lowest_f + j * 2 * W);
    if (in.float_error > 0 && !any_lane(lowest_single < keep_below)) {
      detail::store(lowest_sat + j * W, Pack{} + kInf);
      continue;
    }
    rows.select_agent(j);
    double* row_s = h_s + j * in.padded_steps;
    double* row_d = h_d + j * in.padded_steps;
    double* row_sat = h_sat + j * in.padded_steps;
    Pack lowest = Pack{} + kInf, gap_s, gap_d, sat;
    for (std::size_t k = 0; k < in.padded_steps; k += W) {
      pack_gaps<double, W>(rows, k, gap_s, gap_d, sat);
      detail::store(row_s + k, gap_s);
      detail::store(row_d + k, gap_d);
      detail::store(row_sat + k, sat);
      lowest = sat < lowest ? sat : lowest;
    }
    detail::store(lowest_sat + j * W, lowest);
    const Bits lower = lowest < overall;
    overall = lower ? lowest : overall;
    owner = lower ? Bits{} + static_cast<std::int64_t>(j) : owner;
  }
  std::size_t first_lane = 0;
  for (std::size_t l = 1; l < W; ++l) {
    const bool better = overall[l] < overall[first_lane] ||
                        (overall[l] == overall[first_lane] && owner[l] < owner[first_lane]);
    if (better) first_lane = l;
  }
  const double first = overall[first_lane];
  if (first == kInf) return kInf;  // no valid pair

  // Pass 2: the pair of lowest h_sat first, then every pair that can still lower the min,
  // a pack of steps at a time (most packs hold none).
  const auto nearest = static_cast<std::size_t>(owner[first_lane]);
  const double* nearest_sat = h_sat + nearest * in.padded_steps;
  const std::size_t start =
      nearest * in.padded_steps +
      static_cast<std::size_t>(std::find(nearest_sat, nearest_sat + in.steps, first) - nearest_sat);
  double best = smooth_margin(h_s[start], h_d[start], in.alpha);
  for (std::size_t j = 0; j < in.agents; ++j) {
    Pack lowest;
    detail::load(lowest, lowest_sat + j * W);
    if (!any_lane(lowest - in.slack < best)) continue;
    for (std::size_t k = j * in.padded_steps; k < (j + 1) * in.padded_steps; k += W) {
      Pack sat;
      detail::load(sat, h_sat + k);
      if (!any_lane(sat - in.slack < best)) continue;
      for (std::size_t i = k; i < k + W; ++i) {
        if (i == start || h_sat[i] - in.slack >= best) continue;
        best = std::min(best, smooth_margin(h_s[i], h_d[i], in.alpha));
      }
    }
  }
  return best;
}

// One instantiation of the packed code per instruction set, picked once at run time
// (x86-64-v4 = AVX-512, v3 = AVX2 + FMA, else the SSE2 baseline), so a portable build runs
// the widest code the machine has.
struct PackedLoops {
  PrepareFn prepare;
  double (*min_certified_margin)(const KernelInput&, std::size_t, Scratch&);
  const char* isa;
};

#define CLEARCERT_PACKED_LOOPS(name, attributes, width)                                            \
  attributes bool name##_prepare(PoseLanes& lanes, const double* absent, double x0, double y0,     \
                                 Lanes<float>& single, double& extent) {                           \
    return prepare_lanes<width>(lanes, absent, x0, y0, single, extent);                            \
  }                                                                                                \
  attributes double name##_min_certified(const KernelInput& in, std::size_t c, Scratch& scratch) { \
    return min_certified_margin<width>(in, c, scratch);                                            \
  }                                                                                                \
  constexpr PackedLoops name##_loops{name##_prepare, name##_min_certified, #name};

#if defined(__x86_64__) && defined(__GNUC__)
#define CLEARCERT_X86_DISPATCH 1
CLEARCERT_PACKED_LOOPS(avx512, __attribute__((target("arch=x86-64-v4"))), 8)
CLEARCERT_PACKED_LOOPS(avx2, __attribute__((target("arch=x86-64-v3"))), 4)
#endif
CLEARCERT_PACKED_LOOPS(baseline, , 2)
#undef CLEARCERT_PACKED_LOOPS

// CLEARCERT_KERNEL_ISA=avx2 or =baseline narrows the choice (never widens it beyond what the
// CPU has), so that tests and benchmarks can exercise the portable variants on any machine.
const PackedLoops& packed_loops() {
  static const PackedLoops& chosen = []() -> const PackedLoops& {
    const char* forced = std::getenv("CLEARCERT_KERNEL_ISA");
    const std::string_view cap = forced ? forced : "avx512";
#ifdef CLEARCERT_X86_DISPATCH
    if (cap == "avx512" && __builtin_cpu_supports("x86-64-v4")) return avx512_loops;
    if (cap != "baseline" && __builtin_cpu_supports("x86-64-v3")) return avx2_loops;
#endif
    return baseline_loops;
  }();
  return chosen;
}

KernelInput kernel_input(const EgoCandidates& ego, const AgentFutures& agents,
                         const MarginParams& params) {
  KernelInput in;
  in.candidates = ego.count;
  in.futures = agents.futures;
  in.agents = agents.agents;
  in.steps = ego.steps;
  in.padded_steps = (ego.steps + detail::kRowAlign - 1) / detail::kRowAlign * detail::kRowAlign;
  const std::size_t K = in.steps;
  const std::size_t J = in.agents;
  in.absent.assign(J * in.padded_steps, kInf);
  for (std::size_t j = 0; j < J; ++j) {
    for (std::size_t k = 0; k < K; ++k) {
      if (present(agents, j, k)) in.absent[j * in.padded_steps + k] = 0.0;
    }
    in.half_length.push_back(0.5 * agents.boxes[j].length);
    in.half_width.push_back(0.5 * agents.boxes[j].width);
  }
  in.ego_reach_s = 0.5 * ego.box.length + params.padding.longitudinal;
  in.ego_reach_d = 0.5 * ego.box.width + params.padding.lateral;
  in.alpha = params.alpha;
  in.slack = std::numbers::ln2 / params.alpha;

  // The single-precision copies are centred on the first ego pose.
  in.origin_x = ego.poses[0].x;
  in.origin_y = ego.poses[0].y;
  std::vector<double> ego_padding(in.candidates * in.padded_steps, kInf);
  for (std::size_t c = 0; c < in.candidates; ++c) {
    std::fill_n(ego_padding.begin() + static_cast<std::ptrdiff_t>(c * in.padded_steps), K, 0.0);
  }
  fill_lanes(ego.poses, K, in.padded_steps, {}, ego_padding.data(), in.origin_x, in.origin_y,
             packed_loops().prepare, in.ego, in.ego_f, in.ego_extent);  // validated already
  in.absent_f.assign(in.absent.begin(), in.absent.end());
  in.half_length_f.assign(in.half_length.begin(), in.half_length.end());
  in.half_width_f.assign(in.half_width.begin(), in.half_width.end());
  return in;
}

// A bound on |h_sat in single precision − h_sat in double| for the current future, or 0 to
// turn the single-precision pass off. With u = 2^−24 and every coordinate within M of the
// origin, the centre offset carries ≤ 4uM, its projection ≤ 20uM, R_B ≤ 10u(L_B + W_B)/2 and
// the final subtraction ≤ 2u(|u_r| + R_A,r + μ_r + R_B,r); the bound below doubles the sum.
void set_float_error(KernelInput& in, double agent_extent) {
  const double extent = std::max(in.ego_extent, agent_extent);
  double reach_b = 0;
  for (std::size_t j = 0; j < in.agents; ++j) {
    reach_b = std::max(reach_b, in.half_length[j] + in.half_width[j]);
  }
  const double reach_a = std::max(in.ego_reach_s, in.ego_reach_d);
  const bool small = extent + reach_b + reach_a <= 1e6;  // far from float overflow or coarseness
  in.float_error = small ? 0x1p-24 * (64 * extent + 32 * reach_b + 8 * reach_a) : 0.0;
}

}  // namespace

void validate(const EgoCandidates& ego) {
  require(ego.count > 0, "candidates", "must not be empty");
  require(ego.steps > 0, "candidates.steps", "must be > 0");
  require(ego.poses.size() == ego.count * ego.steps, "candidates.poses",
          "must hold count x steps poses");
  validate_box(ego.box, "ego_box");
  for (std::size_t i = 0; i < ego.poses.size(); ++i) {
    if (is_finite(ego.poses[i])) continue;
    validate_pose(ego.poses[i], "candidates[" + std::to_string(i / ego.steps) + "].poses[" +
                                    std::to_string(i % ego.steps) + "]");
  }
}

void validate(const AgentFutures& a) {
  validate_shape(a);
  const Pose* pose = a.poses.data();
  for (std::size_t f = 0; f < a.futures; ++f) {
    for (std::size_t j = 0; j < a.agents; ++j) {
      for (std::size_t k = 0; k < a.steps; ++k, ++pose) {
        // Absent poses carry no meaning and are never read.
        if (is_finite(*pose) || !present(a, j, k)) continue;
        validate_pose(*pose, "futures[" + std::to_string(f) + "].agents[" + std::to_string(j) +
                                 "].poses[" + std::to_string(k) + "]");
      }
    }
  }
}

void validate(const MarginParams& params) {
  validate_padding(params.padding);
  validate_alpha(params.alpha);
}

void certified_margins(const EgoCandidates& ego, const AgentFutures& agents,
                       const MarginParams& params, std::span<double> out) {
  validate(ego);
  validate_shape(agents);  // the poses are checked as they are read, before `out` is written
  validate(params);
  require(agents.steps == ego.steps, "agents.steps", "must equal the candidates' steps");
  require(out.size() == ego.count * agents.futures, "out", "must hold candidates x futures values");

  KernelInput in = kernel_input(ego, agents, params);
  const PackedLoops& loops = packed_loops();
  const std::size_t per_future = in.agents * in.steps;
  std::vector<double> margins(out.size());
  Scratch scratch(in);
  // Futures outer, candidates inner: one future's agents stay in cache across the candidates.
  for (std::size_t f = 0; f < in.futures; ++f) {
    double agent_extent = 0;
    if (!fill_lanes(agents.poses.subspan(f * per_future, per_future), in.steps, in.padded_steps,
                    agents.valid, in.absent.data(), in.origin_x, in.origin_y, loops.prepare,
                    in.agent, in.agent_f, agent_extent)) {
      validate(agents);  // throws, naming the first non-finite pose
    }
    set_float_error(in, agent_extent);
    for (std::size_t c = 0; c < in.candidates; ++c) {
      margins[c * in.futures + f] = loops.min_certified_margin(in, c, scratch);
    }
  }
  std::copy(margins.begin(), margins.end(), out.begin());
}

const char* batched_kernel_isa() { return packed_loops().isa; }

// Single-trajectory margins go through the scalar pair functions, which share one gap
// computation, so h_c ≤ h_sat ≤ d* also holds exactly for the trajectory minima.
double trajectory_certified_margin(std::span<const Pose> ego, const Box& ego_box,
                                   const AgentFutures& agents, const MarginParams& params) {
  validate_single(ego, ego_box, agents);
  validate(params);
  return min_over_pairs(ego, agents, [&](const Pose& a, const Pose& b, const Box& box) {
    return certified_margin(a, ego_box, b, box, params.padding, params.alpha);
  });
}

double trajectory_sat_margin(std::span<const Pose> ego, const Box& ego_box,
                             const AgentFutures& agents, const Padding& padding) {
  validate_single(ego, ego_box, agents);
  validate_padding(padding);
  return min_over_pairs(ego, agents, [&](const Pose& a, const Pose& b, const Box& box) {
    return sat_margin(a, ego_box, b, box, padding);
  });
}

double trajectory_signed_distance(std::span<const Pose> ego, const Box& ego_box,
                                  const AgentFutures& agents) {
  validate_single(ego, ego_box, agents);
  return min_over_pairs(ego, agents, [&](const Pose& a, const Pose& b, const Box& box) {
    return signed_distance(a, ego_box, b, box);
  });
}

}  // namespace clearcert
