#include "clearcert/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <new>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "clearcert/error.hpp"
#include "kernel.hpp"
#include "pack.hpp"
#include "shape.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool present(const AgentFutures& a, std::size_t j, std::size_t k) {
  return a.valid.empty() || a.valid[j * a.steps + k] != 0;
}

// validate(AgentFutures) without the per-pose checks.
void validate_shape(const AgentFutures& a) {
  require(a.futures > 0, "futures", "must not be empty");
  require(detail::is_product(a.poses.size(), {a.futures, a.agents, a.steps}), "agents.poses",
          "must hold futures x agents x steps poses");
  require(a.boxes.size() == a.agents, "agents.boxes", "must hold one box per agent");
  require(a.valid.empty() || detail::is_product(a.valid.size(), {a.agents, a.steps}),
          "agents.valid", "must be empty or hold agents x steps flags");
  for (std::size_t j = 0; j < a.agents; ++j) {
    validate_box(a.boxes[j], "agents[" + std::to_string(j) + "].box");
  }
}

// The single-trajectory functions' own argument names: `ego`, `ego[k]`, not the batched
// kernel's `candidates[0].poses[k]`.
void validate_single(std::span<const Pose> ego, const Box& ego_box, const AgentFutures& agents) {
  require(!ego.empty(), "ego", "must not be empty");
  validate_box(ego_box, "ego_box");
  for (std::size_t k = 0; k < ego.size(); ++k) {
    if (!is_valid(ego[k])) validate_pose(ego[k], "ego[" + std::to_string(k) + "]");
  }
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
  std::vector<std::size_t> absent_poses;        // agent · steps + step of each absent pose
  std::vector<double> half_length, half_width;  // L_B/2, W_B/2 per agent
  double ego_reach_s, ego_reach_d;              // R_A,s + μ_s, R_A,d + μ_d
  // The single-precision copy for the pruning pass, centred on the first ego pose, and the
  // bound on its error in h_sat for the current future (0: the pass is off).
  Lanes<float> ego_f, agent_f;
  std::vector<float> absent_f, half_length_f, half_width_f;
  // Pass 0 runs one of two loop shapes (whichever needs fewer packs, see kernel_input):
  // steps in the lanes, one candidate at a time, or candidates in the lanes, every candidate
  // at once. The latter reads ego_t, the single-precision ego poses [step][candidate] with the
  // candidates padded to candidate_stride lanes, where x and y hold the ego's own position on
  // its axes, p_Aᵀe_s and p_Aᵀe_d (relative to the origin), so that Δpᵀe_r = p_Bᵀe_r − p_Aᵀe_r
  // takes two operations fewer per pair.
  bool candidates_in_lanes = false;
  std::size_t candidate_stride = 0;
  Lanes<float> ego_t;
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
// the largest |coordinate| over the present lanes (absent[i] == 0). Returns whether every pose
// is valid (is_valid: yaw finite, x − x is 0 exactly for finite x; |x|, |y| <= kMaxCoordinate).
template <std::size_t W>
[[gnu::always_inline]] inline bool prepare_lanes(PoseLanes& lanes, const double* absent,
                                                 double origin_x, double origin_y,
                                                 Lanes<float>& single, double& extent) {
  using Pack = detail::Pack<W>;
  using FloatPack = detail::PackOf<float, W>;
  const std::size_t n = lanes.x.size();
  if (single.x.size() != n) single.resize(n);
  Pack finite_check = Pack{}, largest = Pack{}, coordinate = Pack{};
  for (std::size_t i = 0; i < n; i += W) {
    Pack x, y, yaw, s, c, gone;
    detail::load(x, &lanes.x[i]);
    detail::load(y, &lanes.y[i]);
    detail::load(yaw, &lanes.sin[i]);
    detail::load(gone, absent + i);
    finite_check += (x - x) + (y - y) + (yaw - yaw);
    {
      Pack ax = x, ay = y;  // absent lanes hold 0; a NaN is caught by finite_check
      detail::abs_of<W>(ax);
      detail::abs_of<W>(ay);
      coordinate = ax > coordinate ? ax : coordinate;
      coordinate = ay > coordinate ? ay : coordinate;
    }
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
  bool valid = true;
  for (std::size_t l = 0; l < W; ++l) {
    valid &= finite_check[l] == 0 && coordinate[l] <= kMaxCoordinate;
    extent = std::max(extent, largest[l]);
  }
  return valid;
}

// Copies poses (rows of `steps`) into lanes with rows padded to `padded` steps, then
// prepare_lanes adds cos, sin and the single-precision copy. `absent_poses` lists the indices
// (row · steps + step) of the absent poses, which become the neutral pose (0, 0, 0), whatever
// the caller left there (a list rather than a test per pose: absences are few, and the same
// for every future). Returns whether every present pose is valid, so that validating the
// futures costs no extra pass over them. Instantiated per instruction set like the kernel, so
// that the copy out of the array of structures is vectorized too.
template <std::size_t W>
[[gnu::always_inline]] inline bool fill_lanes(std::span<const Pose> poses, std::size_t steps,
                                              std::size_t padded,
                                              std::span<const std::size_t> absent_poses,
                                              const double* absent, double origin_x,
                                              double origin_y, PoseLanes& lanes,
                                              Lanes<float>& single, double& extent) {
  const std::size_t rows = steps == 0 ? 0 : poses.size() / steps;
  if (lanes.x.size() != rows * padded) lanes.resize(rows * padded);  // padding stays neutral
  double* __restrict x = lanes.x.data();
  double* __restrict y = lanes.y.data();
  double* __restrict yaw = lanes.sin.data();  // prepare_lanes turns it into (cos, sin)
  for (std::size_t r = 0; r < rows; ++r) {
    const Pose* row = &poses[r * steps];
    const std::size_t base = r * padded;
    for (std::size_t k = 0; k < steps; ++k) {
      x[base + k] = row[k].x;
      y[base + k] = row[k].y;
      yaw[base + k] = row[k].yaw;
    }
  }
  for (const std::size_t i : absent_poses) {
    const std::size_t lane = i / steps * padded + i % steps;
    x[lane] = y[lane] = yaw[lane] = 0.0;
  }
  return prepare_lanes<W>(lanes, absent, origin_x, origin_y, single, extent);
}
using FillFn = bool (*)(std::span<const Pose>, std::size_t, std::size_t,
                        std::span<const std::size_t>, const double*, double, double, PoseLanes&,
                        Lanes<float>&, double&);

// A pair that pass 0 could not rule out: agent j at step k (for one candidate).
struct SelectedPair {
  std::uint32_t agent, step;
};

// Scratch space. Per future, from pass 0: each (agent, candidate)'s lowest h_sat in single
// precision, [agent][candidate_stride], and each candidate's threshold; with the candidates
// in the lanes also each candidate's pairs below its threshold, [candidate][up to J·K]. Per
// (candidate, future): each agent's lowest h_sat per pack lane in double, and the exact gaps
// and h_sat per [agent][padded step] (or per selected pair).
struct Scratch {
  // The size of an array over two inputs' dimensions (agents × candidates): each input is in
  // memory, their product need not fit a std::size_t, and a wrapped size would be written far
  // past its end. No allocation can be that large.
  static std::size_t pairing(std::initializer_list<std::size_t> dimensions) {
    const std::optional<std::size_t> n = detail::product(dimensions);
    if (!n) throw std::bad_alloc();
    return *n;
  }

  std::vector<float> lowest_f, threshold;
  std::vector<SelectedPair> selected;
  std::vector<std::size_t> selected_count;
  std::vector<double> lowest_sat, h_s, h_d, h_sat;
  explicit Scratch(const KernelInput& in)
      : lowest_f(pairing({in.agents, in.candidate_stride}), 0.0f),
        threshold(in.candidate_stride, 0.0f),
        selected(in.candidates_in_lanes ? pairing({in.candidates, in.agents, in.steps}) : 0),
        selected_count(in.candidates, 0),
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

// Poses in packs: x, y, cos ψ, sin ψ.
template <class T, std::size_t W>
struct PosePack {
  detail::PackOf<T, W> x, y, cos, sin;
};

// The axis gaps of eq. (1), lane by lane, from the centre offset on the ego axes
// (u_s, u_d = Δpᵀe_s, Δpᵀe_d, signed), the two headings (cos, sin of the ego's and the
// agent's) and the agent's half extents L_B/2, W_B/2 (one for every lane, or a pack).
template <class T, std::size_t W, class Extent>
[[gnu::always_inline]] inline void gaps_on_ego_axes(
    detail::PackOf<T, W>& u_s, detail::PackOf<T, W>& u_d, const PosePack<T, W>& ego,
    const PosePack<T, W>& agent, const Extent& half_length, const Extent& half_width, T ego_reach_s,
    T ego_reach_d, detail::PackOf<T, W>& gap_s, detail::PackOf<T, W>& gap_d) {
  using Pack = detail::PackOf<T, W>;
  // |cos Δψ|, |sin Δψ| from the two rotations.
  Pack cos_rel = agent.cos * ego.cos + agent.sin * ego.sin;
  Pack sin_rel = agent.sin * ego.cos - agent.cos * ego.sin;
  detail::abs_of<T, W>(u_s);
  detail::abs_of<T, W>(u_d);
  detail::abs_of<T, W>(cos_rel);
  detail::abs_of<T, W>(sin_rel);
  // h_r = |Δpᵀe_r| − (R_A,r + μ_r + R_B,r)
  gap_s = u_s - (ego_reach_s + half_length * cos_rel + half_width * sin_rel);
  gap_d = u_d - (ego_reach_d + half_length * sin_rel + half_width * cos_rel);
}

// The axis gaps of eq. (1) of an agent against the ego, lane by lane: the formula of every
// exact gap (full pass and selected pairs alike, so that both see the same numbers) and of
// the per-candidate single-precision pass.
template <class T, std::size_t W, class Extent>
[[gnu::always_inline]] inline void axis_gaps(const PosePack<T, W>& ego, const PosePack<T, W>& agent,
                                             const Extent& half_length, const Extent& half_width,
                                             T ego_reach_s, T ego_reach_d,
                                             detail::PackOf<T, W>& gap_s,
                                             detail::PackOf<T, W>& gap_d) {
  using Pack = detail::PackOf<T, W>;
  const Pack dx = agent.x - ego.x;
  const Pack dy = agent.y - ego.y;
  Pack u_s = dx * ego.cos + dy * ego.sin;
  Pack u_d = dy * ego.cos - dx * ego.sin;
  gaps_on_ego_axes<T, W>(u_s, u_d, ego, agent, half_length, half_width, ego_reach_s, ego_reach_d,
                         gap_s, gap_d);
}

// The axis gaps at steps k … k+W−1 of the selected agent and candidate, and h_sat there (+∞
// where the agent is absent). (Packs travel by reference: by value their calling convention
// would differ per instruction set.)
template <class T, std::size_t W>
[[gnu::always_inline]] inline void pack_gaps(const PairRows<T>& r, std::size_t k,
                                             detail::PackOf<T, W>& gap_s,
                                             detail::PackOf<T, W>& gap_d,
                                             detail::PackOf<T, W>& sat) {
  using detail::load;
  PosePack<T, W> ego, agent;
  detail::PackOf<T, W> absent;
  load(agent.x, r.agent_x + k);
  load(agent.y, r.agent_y + k);
  load(agent.cos, r.agent_cos + k);
  load(agent.sin, r.agent_sin + k);
  load(ego.x, r.ego_x + k);
  load(ego.y, r.ego_y + k);
  load(ego.cos, r.ego_cos + k);
  load(ego.sin, r.ego_sin + k);
  load(absent, r.absent + k);
  axis_gaps<T, W>(ego, agent, r.half_length, r.half_width, r.ego_reach_s, r.ego_reach_d, gap_s,
                  gap_d);
  sat = (gap_s > gap_d ? gap_s : gap_d) + absent;
}

// The next float above a finite x (std::nextafter, without the library call): one step of the
// bit pattern, away from zero above it and towards zero below.
float next_up(float x) {
  if (x == 0) return std::numeric_limits<float>::denorm_min();
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  bits = x > 0 ? bits + 1 : bits - 1;
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

// The threshold of a candidate whose lowest single-precision h_sat over all pairs is
// `nearest`, attained by some pair P. Each single-precision h_sat is within ±float_error of
// the exact one, so the final minimum is ≤ h_c(P) ≤ h_sat(P) ≤ nearest + float_error. A pair
// whose single-precision h_sat is ≥ nearest + 2·float_error + log2/α has an exact h_sat ≥
// nearest + float_error + log2/α, hence h_c ≥ h_sat − log2/α ≥ the final minimum: it cannot
// lower it, and neither can an agent all of whose pairs are like that. The bound is computed
// in double and then raised by one float ulp, which covers the rounding of both the double
// sum (half a double ulp) and its conversion (half a float ulp), so that "≥ threshold" in
// float implies "≥ the bound" in exact arithmetic; it also keeps P itself below it.
float pass_threshold(float nearest, const KernelInput& in) {
  const double bound = double{nearest} + 2 * in.float_error + in.slack;
  constexpr float kFloatInf = std::numeric_limits<float>::infinity();
  if (!(bound < std::numeric_limits<float>::max())) return kFloatInf;  // also +∞ (no pair)
  return next_up(static_cast<float>(bound));
}

// One agent's single-precision h_sat at one step against a pack of candidates (the rows of
// pass 0 with the candidates in the lanes).
template <std::size_t W>
class CandidateLanes {
 public:
  static constexpr std::size_t kLanes = 2 * W;
  using FloatPack = detail::PackOf<float, kLanes>;

  explicit CandidateLanes(const KernelInput& in)
      : in_(in),
        ego_x_(in.ego_t.x.data()),
        ego_y_(in.ego_t.y.data()),
        ego_cos_(in.ego_t.cos.data()),
        ego_sin_(in.ego_t.sin.data()),
        reach_s_(static_cast<float>(in.ego_reach_s)),
        reach_d_(static_cast<float>(in.ego_reach_d)) {}

  void select_agent(std::size_t j) {
    const std::size_t row = j * in_.padded_steps;
    agent_x_ = in_.agent_f.x.data() + row;
    agent_y_ = in_.agent_f.y.data() + row;
    agent_cos_ = in_.agent_f.cos.data() + row;
    agent_sin_ = in_.agent_f.sin.data() + row;
    absent_ = in_.absent_f.data() + row;
    half_length_ = in_.half_length_f[j];
    half_width_ = in_.half_width_f[j];
  }
  bool present(std::size_t k) const { return absent_[k] == 0; }

  // x in every lane (not FloatPack{} + x, which the compiler must keep as an addition: it
  // turns −0 into +0).
  [[gnu::always_inline]] static void splat(float x, FloatPack& v) {
    float lanes[kLanes];
    std::fill_n(lanes, kLanes, x);
    detail::load(v, lanes);
  }

  // h_sat of the selected agent at step k (present) against candidates c … c+kLanes−1.
  [[gnu::always_inline]] void sat(std::size_t k, std::size_t c, FloatPack& out) const {
    PosePack<float, kLanes> agent, ego;
    splat(agent_x_[k], agent.x);
    splat(agent_y_[k], agent.y);
    splat(agent_cos_[k], agent.cos);
    splat(agent_sin_[k], agent.sin);
    const std::size_t i = k * in_.candidate_stride + c;
    detail::load(ego.x, ego_x_ + i);
    detail::load(ego.y, ego_y_ + i);
    detail::load(ego.cos, ego_cos_ + i);
    detail::load(ego.sin, ego_sin_ + i);
    // Δpᵀe_s = p_Bᵀe_s − p_Aᵀe_s (ego.x), Δpᵀe_d = p_Bᵀe_d − p_Aᵀe_d (ego.y).
    FloatPack u_s = agent.x * ego.cos + agent.y * ego.sin - ego.x;
    FloatPack u_d = agent.y * ego.cos - agent.x * ego.sin - ego.y;
    FloatPack gap_s, gap_d;
    gaps_on_ego_axes<float, kLanes>(u_s, u_d, ego, agent, half_length_, half_width_, reach_s_,
                                    reach_d_, gap_s, gap_d);
    out = gap_s > gap_d ? gap_s : gap_d;
  }

 private:
  const KernelInput& in_;
  const float *ego_x_, *ego_y_, *ego_cos_, *ego_sin_;
  const float *agent_x_ = nullptr, *agent_y_ = nullptr, *agent_cos_ = nullptr,
              *agent_sin_ = nullptr, *absent_ = nullptr;
  float half_length_ = 0, half_width_ = 0, reach_s_, reach_d_;
};

// Pass 0, in single precision at twice the double lanes: every (agent, candidate)'s lowest
// h_sat to within ±float_error, and each candidate's threshold; the exact passes skip what is
// at or above it (usually all but one to three pairs).
//
// Candidates in the lanes: the agent's pose at step k is broadcast against the candidates'
// poses at step k, so every lane is one candidate's pair, the minimum over steps needs no
// reduction across lanes, and absent steps are skipped rather than computed. Then each
// candidate's pairs below its threshold are listed for the exact pass (min_selected_margin):
// the agents below it for some candidate (a few) go through the same loop again, which costs
// less than keeping every pair's h_sat in memory.
template <std::size_t W>
[[gnu::always_inline]] inline void lowest_sat_across_candidates(const KernelInput& in,
                                                                Scratch& scratch) {
  using Lanes = CandidateLanes<W>;
  using FloatPack = typename Lanes::FloatPack;
  constexpr std::size_t kLanes = Lanes::kLanes;
  constexpr float kFloatInf = std::numeric_limits<float>::infinity();
  const std::size_t stride = in.candidate_stride, K = in.steps;
  float* lowest_f = scratch.lowest_f.data();
  float* nearest = scratch.threshold.data();  // the lowest over agents, then the threshold
  std::fill_n(nearest, stride, kFloatInf);
  Lanes lanes(in);
  for (std::size_t j = 0; j < in.agents; ++j) {
    lanes.select_agent(j);
    for (std::size_t c = 0; c < stride; c += kLanes) {
      FloatPack lowest = FloatPack{} + kFloatInf, sat;
      for (std::size_t k = 0; k < K; ++k) {
        if (!lanes.present(k)) continue;
        lanes.sat(k, c, sat);
        lowest = sat < lowest ? sat : lowest;
      }
      detail::store(lowest_f + j * stride + c, lowest);
      FloatPack overall;
      detail::load(overall, nearest + c);
      detail::store(nearest + c, lowest < overall ? lowest : overall);
    }
  }
  for (std::size_t c = 0; c < stride; ++c) {
    // Padding lanes select nothing.
    nearest[c] = c < in.candidates ? pass_threshold(nearest[c], in) : -kFloatInf;
  }

  // The pairs below each candidate's threshold, agent by agent (skipping the agents that are
  // at or above it for every candidate, which is most of them), step by step.
  const float* threshold = nearest;
  std::size_t* count = scratch.selected_count.data();
  std::fill_n(count, in.candidates, 0);
  SelectedPair* selected = scratch.selected.data();
  const std::size_t capacity = in.agents * K;  // per candidate
  for (std::size_t j = 0; j < in.agents; ++j) {
    lanes.select_agent(j);
    for (std::size_t c = 0; c < stride; c += kLanes) {
      FloatPack lowest, below;
      detail::load(lowest, lowest_f + j * stride + c);
      detail::load(below, threshold + c);
      if (!any_lane(lowest < below)) continue;
      for (std::size_t k = 0; k < K; ++k) {
        if (!lanes.present(k)) continue;
        FloatPack sat;
        lanes.sat(k, c, sat);
        const auto inside = sat < below;
        if (!any_lane(inside)) continue;
        for (std::size_t l = 0; l < kLanes; ++l) {
          if (inside[l] == 0) continue;
          const std::size_t candidate = c + l;
          selected[candidate * capacity + count[candidate]++] = {static_cast<std::uint32_t>(j),
                                                                 static_cast<std::uint32_t>(k)};
        }
      }
    }
  }
}

// min over valid (agent, step) of h_c for candidate c against the future in `in.agent`, from
// the pairs pass 0 selected (lowest_sat_across_candidates): their exact gaps, gathered into
// packs and computed by the very code of the full pass (axis_gaps), then the log/exp only for
// pairs with h_sat − log2/α below the best h_c so far, starting from the lowest h_sat. Every
// pair left out has h_c ≥ the minimum (pass_threshold), so this is exactly the minimum of
// smooth_margin over every valid pair's gaps, as in min_certified_margin.
template <std::size_t W>
[[gnu::always_inline]] inline double min_selected_margin(const KernelInput& in, std::size_t c,
                                                         Scratch& scratch) {
  // Packs of two pairs whatever the instruction set: usually only one to three pairs are
  // selected, and gathering them is the cost. Lane arithmetic is the same at any width, so the
  // gaps equal those of the full pass.
  constexpr std::size_t kPairs = 2;
  using Pack = detail::Pack<kPairs>;
  const std::size_t n = scratch.selected_count[c];
  if (n == 0) return kInf;  // no valid pair
  const SelectedPair* pairs = scratch.selected.data() + c * in.agents * in.steps;
  double* h_s = scratch.h_s.data();  // room for n rounded up to kPairs (J·padded_steps ≥ that)
  double* h_d = scratch.h_d.data();
  double* h_sat = scratch.h_sat.data();
  const std::size_t ego_row = c * in.padded_steps;
  for (std::size_t i = 0; i < n; i += kPairs) {
    // Two pairs, built in registers (scalar stores read back as one pack would stall).
    const SelectedPair p = pairs[i], q = pairs[std::min(i + 1, n - 1)];  // q repeats p at the end
    const std::size_t e0 = ego_row + p.step, e1 = ego_row + q.step;
    const std::size_t a0 = p.agent * in.padded_steps + p.step;
    const std::size_t a1 = q.agent * in.padded_steps + q.step;
    const PosePack<double, kPairs> ego{{in.ego.x[e0], in.ego.x[e1]},
                                       {in.ego.y[e0], in.ego.y[e1]},
                                       {in.ego.cos[e0], in.ego.cos[e1]},
                                       {in.ego.sin[e0], in.ego.sin[e1]}};
    const PosePack<double, kPairs> agent{{in.agent.x[a0], in.agent.x[a1]},
                                         {in.agent.y[a0], in.agent.y[a1]},
                                         {in.agent.cos[a0], in.agent.cos[a1]},
                                         {in.agent.sin[a0], in.agent.sin[a1]}};
    const Pack half_length{in.half_length[p.agent], in.half_length[q.agent]};
    const Pack half_width{in.half_width[p.agent], in.half_width[q.agent]};
    Pack gap_s, gap_d;
    axis_gaps<double, kPairs>(ego, agent, half_length, half_width, in.ego_reach_s, in.ego_reach_d,
                              gap_s, gap_d);
    detail::store(h_s + i, gap_s);
    detail::store(h_d + i, gap_d);
    detail::store(h_sat + i, gap_s > gap_d ? gap_s : gap_d);
  }
  const std::size_t first = static_cast<std::size_t>(std::min_element(h_sat, h_sat + n) - h_sat);
  double best = smooth_margin(h_s[first], h_d[first], in.alpha);
  for (std::size_t i = 0; i < n; ++i) {
    if (i == first || h_sat[i] - in.slack >= best) continue;
    best = std::min(best, smooth_margin(h_s[i], h_d[i], in.alpha));
  }
  return best;
}

// The same, steps in the lanes, one candidate at a time: fewer packs when there are few
// candidates (a pack of candidates would be mostly padding).
template <std::size_t W>
[[gnu::always_inline]] inline void lowest_sat_per_candidate(const KernelInput& in,
                                                            Scratch& scratch) {
  constexpr std::size_t kLanes = 2 * W;
  using FloatPack = detail::PackOf<float, kLanes>;
  constexpr float kFloatInf = std::numeric_limits<float>::infinity();
  const std::size_t stride = in.candidate_stride;
  for (std::size_t c = 0; c < in.candidates; ++c) {
    PairRows<float> rows(in.ego_f, in.agent_f, in.absent_f, in.half_length_f, in.half_width_f, in,
                         c);
    float nearest = kFloatInf;
    for (std::size_t j = 0; j < in.agents; ++j) {
      rows.select_agent(j);
      FloatPack lowest = FloatPack{} + kFloatInf, gap_s, gap_d, sat;
      for (std::size_t k = 0; k < in.padded_steps; k += kLanes) {
        pack_gaps<float, kLanes>(rows, k, gap_s, gap_d, sat);
        lowest = sat < lowest ? sat : lowest;
      }
      float agent_lowest = lowest[0];
      for (std::size_t l = 1; l < kLanes; ++l) agent_lowest = std::min(agent_lowest, lowest[l]);
      scratch.lowest_f[j * stride + c] = agent_lowest;
      nearest = std::min(nearest, agent_lowest);
    }
    scratch.threshold[c] = pass_threshold(nearest, in);
  }
}

// min over valid (agent, step) of h_c for candidate c against the future in `in.agent`,
// after pass 0 (if on) has filled scratch.lowest_f and scratch.threshold for this future.
//
// Pass 1 computes the exact gaps of the agents that pass 0 kept, and pass 2 takes the log/exp
// only where it can matter: since h_sat − log2/α ≤ h_c ≤ h_sat (smooth_margin keeps both in
// floating point), a pair whose h_sat − log2/α is not below the best h_c so far cannot lower
// it. Starting from the pair of lowest h_sat, only packs of steps with a pair below
// best + log2/α are searched. The result is exactly the minimum of smooth_margin over every
// valid pair's gaps.
template <std::size_t W>
[[gnu::always_inline]] inline double min_certified_margin(const KernelInput& in, std::size_t c,
                                                          Scratch& scratch) {
  using Pack = detail::Pack<W>;
  double* lowest_sat = scratch.lowest_sat.data();  // [agent][lane]
  double* h_s = scratch.h_s.data();
  double* h_d = scratch.h_d.data();
  double* h_sat = scratch.h_sat.data();
  // [agent][candidate_stride], indexed only for agents that exist: a query without agents
  // leaves it empty, and offsetting its null data() would be undefined.
  const float* lowest_f = scratch.lowest_f.data();
  const float threshold = scratch.threshold[c];
  const bool pruned = in.float_error > 0;

  // Pass 1: the exact gaps of the remaining agents, kept for pass 2 (so that both passes see
  // the very same numbers), and each agent's lowest h_sat per lane. `owner` records, per
  // lane, the first agent that holds the lowest h_sat there.
  using Bits = detail::PackBits<W>;
  PairRows<double> rows(in.ego, in.agent, in.absent, in.half_length, in.half_width, in, c);
  Pack overall = Pack{} + kInf;
  Bits owner = Bits{};
  for (std::size_t j = 0; j < in.agents; ++j) {
    if (pruned && !(lowest_f[j * in.candidate_stride + c] < threshold)) {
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
  FillFn fill;
  void (*lowest_single)(const KernelInput&, Scratch&);  // pass 0, for one future
  double (*min_certified_margin)(const KernelInput&, std::size_t, Scratch&);
  std::size_t single_lanes;  // floats per pack in pass 0
  const char* isa;
};

#define CLEARCERT_PACKED_LOOPS(name, attributes, width)                                            \
  attributes bool name##_fill(std::span<const Pose> poses, std::size_t steps, std::size_t padded,  \
                              std::span<const std::size_t> absent_poses, const double* absent,     \
                              double x0, double y0, PoseLanes& lanes, Lanes<float>& single,        \
                              double& extent) {                                                    \
    return fill_lanes<width>(poses, steps, padded, absent_poses, absent, x0, y0, lanes, single,    \
                             extent);                                                              \
  }                                                                                                \
  attributes void name##_lowest_single(const KernelInput& in, Scratch& scratch) {                  \
    if (in.candidates_in_lanes) {                                                                  \
      lowest_sat_across_candidates<width>(in, scratch);                                            \
    } else {                                                                                       \
      lowest_sat_per_candidate<width>(in, scratch);                                                \
    }                                                                                              \
  }                                                                                                \
  attributes double name##_min_certified(const KernelInput& in, std::size_t c, Scratch& scratch) { \
    if (in.candidates_in_lanes && in.float_error > 0) {                                            \
      return min_selected_margin<width>(in, c, scratch);                                           \
    }                                                                                              \
    return min_certified_margin<width>(in, c, scratch);                                            \
  }                                                                                                \
  constexpr PackedLoops name##_loops{name##_fill, name##_lowest_single, name##_min_certified,      \
                                     2 * (width), #name};

// GCC's x86-64 micro-architecture levels; clang 14 has neither the target("arch=x86-64-vN")
// attribute nor the __builtin_cpu_supports level names, so a clang build (the fuzzers) runs
// the portable loops.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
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
    [[maybe_unused]] const std::string_view cap = forced ? forced : "avx512";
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
      if (present(agents, j, k)) {
        in.absent[j * in.padded_steps + k] = 0.0;
      } else {
        in.absent_poses.push_back(j * K + k);
      }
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
  packed_loops().fill(ego.poses, K, in.padded_steps, {}, ego_padding.data(), in.origin_x,
                      in.origin_y, in.ego, in.ego_f, in.ego_extent);  // validated already
  in.absent_f.assign(in.absent.begin(), in.absent.end());

  // Pass 0's loop shape: the one with fewer packs per (future, agent), candidates in the lanes
  // on a tie (it also skips absent steps and needs no reduction across lanes).
  const std::size_t lanes = packed_loops().single_lanes;
  const std::size_t candidate_packs = (in.candidates + lanes - 1) / lanes;
  const std::size_t step_packs = (K + lanes - 1) / lanes;
  in.candidates_in_lanes = candidate_packs * K <= in.candidates * step_packs;
  in.candidate_stride = candidate_packs * lanes;
  if (in.candidates_in_lanes) {
    in.ego_t.resize(K * in.candidate_stride);  // padding lanes: the neutral pose
    for (std::size_t c = 0; c < in.candidates; ++c) {
      for (std::size_t k = 0; k < K; ++k) {
        const std::size_t from = c * in.padded_steps + k, to = k * in.candidate_stride + c;
        // In double from the double lanes, then rounded once (set_float_error); kept within
        // float range like prepare_lanes does (beyond 1e6 m the pass is off anyway).
        const double x = in.ego.x[from] - in.origin_x, y = in.ego.y[from] - in.origin_y;
        const double cos = in.ego.cos[from], sin = in.ego.sin[from];
        in.ego_t.x[to] = static_cast<float>(std::clamp(x * cos + y * sin, -1e30, 1e30));
        in.ego_t.y[to] = static_cast<float>(std::clamp(y * cos - x * sin, -1e30, 1e30));
        in.ego_t.cos[to] = in.ego_f.cos[from];
        in.ego_t.sin[to] = in.ego_f.sin[from];
      }
    }
  }
  in.half_length_f.assign(in.half_length.begin(), in.half_length.end());
  in.half_width_f.assign(in.half_width.begin(), in.half_width.end());
  return in;
}

// A bound on |h_sat in single precision − h_sat in double| for the current future, or 0 to
// turn the single-precision pass off. With u = 2^−24 and every coordinate within M of the
// origin, the centre offset carries ≤ 4uM, its projection ≤ 20uM, R_B ≤ 10u(L_B + W_B)/2 and
// the final subtraction ≤ 2u(|u_r| + R_A,r + μ_r + R_B,r); the bound below doubles the sum.
// The candidates-in-lanes pass forms the projection as p_Bᵀe_r − p_Aᵀe_r instead, with p_Aᵀe_r
// (|·| ≤ √2·M) computed in double and rounded once: rounding p_B, cos, sin and p_Aᵀe_r costs
// ≤ 3·√2·uM, the at most four operations on terms of magnitude ≤ M, M, (1 + √2)M and 2√2·M
// another ≤ 7.3uM (a fused multiply-add only drops roundings), so ≤ 12uM in all, within the
// 24uM budgeted above for the centre offset and its projection together.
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
  require(detail::is_product(ego.poses.size(), {ego.count, ego.steps}), "candidates.poses",
          "must hold count x steps poses");
  validate_box(ego.box, "ego_box");
  for (std::size_t i = 0; i < ego.poses.size(); ++i) {
    if (is_valid(ego.poses[i])) continue;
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
        if (is_valid(*pose) || !present(a, j, k)) continue;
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
  detail::validate_margin_inputs(ego, agents, params);
  require(detail::is_product(out.size(), {ego.count, agents.futures}), "out",
          "must hold candidates x futures values");
  detail::checked_certified_margins(ego, agents, params, out);
}

void detail::validate_margin_inputs(const EgoCandidates& ego, const AgentFutures& agents,
                                    const MarginParams& params) {
  validate(ego);
  validate_shape(agents);  // the poses are checked as they are read, before `out` is written
  validate(params);
  require(agents.steps == ego.steps, "agents.steps", "must equal the candidates' steps");
}

void detail::checked_certified_margins(const EgoCandidates& ego, const AgentFutures& agents,
                                       const MarginParams& params, std::span<double> out) {
  KernelInput in = kernel_input(ego, agents, params);
  const PackedLoops& loops = packed_loops();
  const std::size_t per_future = in.agents * in.steps;
  std::vector<double> margins(out.size());
  Scratch scratch(in);
  // Futures outer, candidates inner: one future's agents stay in cache across the candidates.
  for (std::size_t f = 0; f < in.futures; ++f) {
    double agent_extent = 0;
    if (!loops.fill(agents.poses.subspan(f * per_future, per_future), in.steps, in.padded_steps,
                    in.absent_poses, in.absent.data(), in.origin_x, in.origin_y, in.agent,
                    in.agent_f, agent_extent)) {
      validate(agents);  // throws, naming the first invalid pose
    }
    set_float_error(in, agent_extent);
    if (in.float_error > 0) loops.lowest_single(in, scratch);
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
