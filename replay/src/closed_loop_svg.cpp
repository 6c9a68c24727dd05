// The closed-loop case figure, drawn by hand like coverage.svg (svg.cpp): fixed layout and
// snprintf-formatted numbers, so the bytes depend on the case alone.
#include "clearcert/replay/closed_loop_svg.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/geometry.hpp"

namespace clearcert::replay {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kWidth = 900, kHeight = 720;
constexpr double kPanel = 360, kPanelTop = 62;
constexpr double kPanelLeft[2] = {50, 490};
constexpr double kMargin = 25;    // metres around the fitted egos and agent
constexpr double kScaleBar = 10;  // metres
constexpr double kPlotLeft = 70, kPlotRight = 700, kPlotTop = 500, kPlotBottom = 664;
constexpr double kClip = 15;       // metres: a far agent must not flatten the interesting part
constexpr double kMinTop = 2;      // metres: the 1 m threshold always has room above it
constexpr double kMaxPixel = 1e6;  // far-off points stay short to print; the clip hides them

constexpr const char* kPolicyName[2] = {"Native", "Intervention (proposed)"};
constexpr const char* kPolicyColor[2] = {"#1f77b4", "#ff7f0e"};
constexpr const char* kPolicyId[2] = {"native", "proposed"};
constexpr const char* kClosestColor = "#d62728";
constexpr const char* kAgentColor = "#9e9e9e";

// Fixed decimals; clamped so the buffer always suffices, and a value that rounds to zero
// prints without a sign ("-0.0" would make equal figures differ in bytes only).
std::string fixed(double v, int digits) {
  v = std::clamp(v, -kMaxPixel, kMaxPixel);
  if (std::abs(v) < 0.5 * std::pow(10.0, -digits)) v = 0.0;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string f(double v) { return fixed(v, 1); }

std::string escape(std::string_view s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

// "intervention" → "Intervention" for the title; ASCII only, so the result is locale-free.
std::string capitalized(std::string s) {
  if (!s.empty() && s[0] >= 'a' && s[0] <= 'z') s[0] = static_cast<char>(s[0] - 'a' + 'A');
  return s;
}

struct Pt {
  double x, y;
};

// Path data through the finite points: a non-finite point ends the run, leaving a gap. A run
// of one point gets a tiny segment so that, with round caps, it still shows as a dot.
std::string path_data(const std::vector<Pt>& pts) {
  std::string d;
  std::size_t run = 0;
  for (const Pt& p : pts) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      if (run == 1) d += " l0.1,0";
      run = 0;
      continue;
    }
    if (!d.empty()) d += ' ';
    d += run == 0 ? 'M' : 'L';
    d += f(p.x) + "," + f(p.y);
    ++run;
  }
  if (run == 1) d += " l0.1,0";
  return d;
}

void path(std::ostringstream& o, const std::vector<Pt>& pts, const char* color, double width,
          std::string_view extra) {
  const std::string d = path_data(pts);
  if (d.empty()) return;
  o << "<path d=\"" << d << "\" fill=\"none\" stroke=\"" << color << "\" stroke-width=\""
    << f(width) << "\" stroke-linecap=\"round\" stroke-linejoin=\"round\"" << extra << "/>\n";
}

void line(std::ostringstream& o, double x1, double y1, double x2, double y2,
          std::string_view attributes) {
  o << "<line x1=\"" << f(x1) << "\" y1=\"" << f(y1) << "\" x2=\"" << f(x2) << "\" y2=\"" << f(y2)
    << "\" " << attributes << "/>\n";
}

void text(std::ostringstream& o, double x, double y, std::string_view attributes,
          std::string_view content) {
  o << "<text x=\"" << f(x) << "\" y=\"" << f(y) << "\"" << (attributes.empty() ? "" : " ")
    << attributes << ">" << content << "</text>\n";
}

// The square world window shared by both panels, mapped onto one panel (+y up).
struct Window {
  double cx = 0, cy = 0, half = kMargin;
};

struct Panel {
  Window w;
  double left;
  double scale() const { return kPanel / (2 * w.half); }
  Pt map(double x, double y) const {
    return {left + kPanel / 2 + (x - w.cx) * scale(),
            kPanelTop + kPanel / 2 - (y - w.cy) * scale()};
  }
  Pt map(const Pose& p) const {
    return is_valid(p) ? map(p.x, p.y) : Pt{std::nan(""), std::nan("")};
  }
};

const Pose* pose_at(const std::vector<Pose>& path, std::size_t i) {
  return i < path.size() && is_valid(path[i]) ? &path[i] : nullptr;
}

Window fit_window(const ClosedLoopCase& c, const Pose* closest) {
  double lo_x = kInf, lo_y = kInf, hi_x = -kInf, hi_y = -kInf;
  for (const Pose* p :
       {pose_at(c.native_path, c.frame), pose_at(c.proposed_path, c.frame), closest}) {
    if (p == nullptr) continue;
    lo_x = std::min(lo_x, p->x), hi_x = std::max(hi_x, p->x);
    lo_y = std::min(lo_y, p->y), hi_y = std::max(hi_y, p->y);
  }
  if (lo_x > hi_x) return {};
  return {(lo_x + hi_x) / 2, (lo_y + hi_y) / 2, std::max(hi_x - lo_x, hi_y - lo_y) / 2 + kMargin};
}

// A rotated rectangle, with a stroke from its centre to its front edge to show the heading.
void box(std::ostringstream& o, const Panel& p, const Pose& pose, const Box& b, const char* fill,
         double opacity) {
  if (!is_valid(pose) || !std::isfinite(b.length) || !std::isfinite(b.width) || b.length <= 0 ||
      b.width <= 0) {
    return;
  }
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  const double hl = b.length / 2, hw = b.width / 2;
  const double corners[4][2] = {{hl, hw}, {-hl, hw}, {-hl, -hw}, {hl, -hw}};
  o << "<polygon points=\"";
  for (int k = 0; k < 4; ++k) {
    const Pt q = p.map(pose.x + c * corners[k][0] - s * corners[k][1],
                       pose.y + s * corners[k][0] + c * corners[k][1]);
    o << (k == 0 ? "" : " ") << f(q.x) << "," << f(q.y);
  }
  o << "\" fill=\"" << fill << "\" fill-opacity=\"" << fixed(opacity, 2)
    << "\" stroke=\"black\" stroke-width=\"0.8\"/>\n";
  const Pt centre = p.map(pose.x, pose.y), front = p.map(pose.x + c * hl, pose.y + s * hl);
  line(o, centre.x, centre.y, front.x, front.y, "stroke=\"black\" stroke-width=\"0.8\"");
}

std::vector<Pt> mapped(const Panel& p, const std::vector<Pose>& poses, std::size_t from,
                       std::size_t to) {
  std::vector<Pt> out;
  for (std::size_t i = from; i < std::min(to, poses.size()); ++i) out.push_back(p.map(poses[i]));
  return out;
}

double clearance_at(const std::vector<double>& trace, std::size_t frame) {
  return frame < trace.size() ? trace[frame] : kInf;
}

std::string caption(double d) {
  if (!std::isfinite(d)) return "d* — no agent";
  return "d* = " + fixed(d, 2) + " m" + (d < 0 ? " (overlap)" : "");
}

void draw_panel(std::ostringstream& o, const ClosedLoopCase& c, int policy, const Window& w,
                std::size_t closest) {
  const Panel p{w, kPanelLeft[policy]};
  const std::vector<Pose>& ego = policy == 0 ? c.native_path : c.proposed_path;
  const char* color = kPolicyColor[policy];
  text(o, p.left + kPanel / 2, kPanelTop - 8, "text-anchor=\"middle\" font-size=\"14\"",
       kPolicyName[policy]);
  o << "<g clip-path=\"url(#clip-" << kPolicyId[policy] << ")\">\n";
  const std::size_t n_agents = std::min(c.agent_poses.size(), c.agent_boxes.size());
  for (std::size_t i = 0; i < n_agents; ++i) {
    if (i != closest) box(o, p, c.agent_poses[i], c.agent_boxes[i], kAgentColor, 0.6);
  }
  path(o, mapped(p, ego, 0, c.frame + 1), color, 2, " stroke-opacity=\"0.35\"");
  path(o, mapped(p, ego, c.frame, ego.size()), color, 2, " stroke-dasharray=\"6,4\"");
  if (closest < n_agents) {
    std::vector<Pt> future{p.map(c.agent_poses[closest])};
    const std::vector<Pt> rest = mapped(p, c.closest_future, 0, c.closest_future.size());
    future.insert(future.end(), rest.begin(), rest.end());
    path(o, future, kClosestColor, 2, "");
    box(o, p, c.agent_poses[closest], c.agent_boxes[closest], kClosestColor, 0.85);
  }
  if (const Pose* at = pose_at(ego, c.frame)) box(o, p, *at, c.ego_box, color, 0.85);
  o << "</g>\n";
  o << "<rect x=\"" << f(p.left) << "\" y=\"" << f(kPanelTop) << "\" width=\"" << f(kPanel)
    << "\" height=\"" << f(kPanel) << "\" fill=\"none\" stroke=\"black\"/>\n";
  // Scale bar, bottom left.
  const double bx = p.left + 14, by = kPanelTop + kPanel - 16, bl = kScaleBar * p.scale();
  line(o, bx, by, bx + bl, by, "stroke=\"black\" stroke-width=\"2\"");
  line(o, bx, by - 4, bx, by + 4, "stroke=\"black\"");
  line(o, bx + bl, by - 4, bx + bl, by + 4, "stroke=\"black\"");
  text(o, bx + bl / 2, by - 6, "text-anchor=\"middle\" font-size=\"11\"", "10 m");
  const double d = clearance_at(policy == 0 ? c.native_clearance : c.proposed_clearance, c.frame);
  text(o, p.left + kPanel / 2, kPanelTop + kPanel + 20, "text-anchor=\"middle\"", caption(d));
}

// A round tick step (1, 2 or 5 × 10^k) giving at most `max_ticks` intervals over `span`.
double tick_step(double span, int max_ticks) {
  double step = std::pow(10.0, std::floor(std::log10(span / max_ticks)));
  for (int k = 0; span / step > max_ticks && k < 8; ++k) step *= (k % 3 == 1) ? 2.5 : 2;
  return step;
}

int tick_digits(double step) { return step < 0.1 ? 2 : step < 1 ? 1 : 0; }

void draw_traces(std::ostringstream& o, const ClosedLoopCase& c, double dt) {
  const std::size_t n = std::max(c.native_clearance.size(), c.proposed_clearance.size());
  double t_max =
      std::max(n > 0 ? static_cast<double>(n - 1) * dt : 0.0, static_cast<double>(c.frame) * dt);
  if (!(t_max > 0) || !std::isfinite(t_max)) t_max = 1;
  double v_min = kInf, v_max = -kInf;
  for (const auto* trace : {&c.native_clearance, &c.proposed_clearance}) {
    for (double v : *trace) {
      if (std::isfinite(v)) v_min = std::min(v_min, v), v_max = std::max(v_max, v);
    }
  }
  const double lo = std::min(-0.5, v_min);
  const double hi = std::max(std::min(v_max, kClip), kMinTop);
  const auto tx = [&](double t) { return kPlotLeft + t / t_max * (kPlotRight - kPlotLeft); };
  const auto vy = [&](double v) {
    return kPlotBottom - (std::min(v, hi) - lo) / (hi - lo) * (kPlotBottom - kPlotTop);
  };
  // Grid, ticks and labels.
  const double ys = tick_step(hi - lo, 6), xs = tick_step(t_max, 10);
  for (double k = std::ceil(lo / ys - 1e-9); k * ys <= hi + 1e-9 * ys; ++k) {
    const double v = k * ys;
    line(o, kPlotLeft, vy(v), kPlotRight, vy(v), "stroke=\"#e5e5e5\"");
    text(o, kPlotLeft - 8, vy(v) + 4, "text-anchor=\"end\"", fixed(v, tick_digits(ys)));
  }
  for (double k = 0; k * xs <= t_max + 1e-9 * xs; ++k) {
    const double t = k * xs;
    line(o, tx(t), kPlotTop, tx(t), kPlotBottom, "stroke=\"#e5e5e5\"");
    text(o, tx(t), kPlotBottom + 18, "text-anchor=\"middle\"", fixed(t, tick_digits(xs)));
  }
  o << "<rect x=\"" << f(kPlotLeft) << "\" y=\"" << f(kPlotTop) << "\" width=\""
    << f(kPlotRight - kPlotLeft) << "\" height=\"" << f(kPlotBottom - kPlotTop)
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  text(o, (kPlotLeft + kPlotRight) / 2, kHeight - 14, "text-anchor=\"middle\"", "Time (s)");
  o << "<text transform=\"translate(24," << f((kPlotTop + kPlotBottom) / 2)
    << ") rotate(-90)\" text-anchor=\"middle\">Clearance d* (m)</text>\n";
  if (v_max > kClip) {
    text(o, kPlotRight, kPlotTop - 6, "text-anchor=\"end\" font-size=\"11\"",
         "y axis clipped at 15 m");
  }
  // Contact and threshold lines, and the illustrated frame.
  line(o, kPlotLeft, vy(0), kPlotRight, vy(0),
       "class=\"contact\" stroke=\"black\" stroke-dasharray=\"6,4\"");
  line(o, kPlotLeft, vy(1), kPlotRight, vy(1),
       "class=\"threshold\" stroke=\"#555\" stroke-dasharray=\"3,3\"");
  // Labelled in the right margin at their heights; on a tall axis the two lines are a few
  // pixels apart, so the upper label is pushed clear of the lower one.
  text(o, kPlotRight + 6, vy(0) + 4, "font-size=\"11\"", "contact 0 m");
  text(o, kPlotRight + 6, std::min(vy(1), vy(0) - 12) + 4, "font-size=\"11\"", "1 m threshold");
  const double t_frame = static_cast<double>(c.frame) * dt;
  line(o, tx(t_frame), kPlotTop, tx(t_frame), kPlotBottom,
       "class=\"frame\" stroke=\"#444\" stroke-width=\"1.2\"");
  const bool label_left = tx(t_frame) > (kPlotLeft + kPlotRight) / 2;
  text(o, tx(t_frame) + (label_left ? -4 : 4), kPlotTop + 14,
       label_left ? "text-anchor=\"end\" font-size=\"11\"" : "font-size=\"11\"",
       "t = " + fixed(t_frame, 1) + " s");
  // Where the shorter rollout ended (its route ran out): the diagnostic compares the policies
  // up to there only, so what the other trace does after it is no outcome of the intervention.
  const std::size_t native_frames = c.native_clearance.size();
  const std::size_t proposed_frames = c.proposed_clearance.size();
  if (c.compared_frames > 0 && native_frames != proposed_frames &&
      c.compared_frames == std::min(native_frames, proposed_frames)) {
    const double t_end = static_cast<double>(c.compared_frames - 1) * dt;
    o << "<rect class=\"not-compared\" x=\"" << f(tx(t_end)) << "\" y=\"" << f(kPlotTop)
      << "\" width=\"" << f(kPlotRight - tx(t_end)) << "\" height=\"" << f(kPlotBottom - kPlotTop)
      << "\" fill=\"#000\" fill-opacity=\"0.06\"/>\n";
    line(o, tx(t_end), kPlotTop, tx(t_end), kPlotBottom,
         "class=\"compared-end\" stroke=\"#444\" stroke-dasharray=\"2,3\"");
    const bool ended_left = tx(t_end) > (kPlotLeft + kPlotRight) / 2;
    text(o, tx(t_end) + (ended_left ? -4 : 4), kPlotTop + 28,
         ended_left ? "text-anchor=\"end\" font-size=\"11\"" : "font-size=\"11\"",
         std::string(native_frames < proposed_frames ? "native" : "intervention")
             .append(" rollout ends: not compared after"));
  }
  // Traces and legend.
  for (int policy = 0; policy < 2; ++policy) {
    const std::vector<double>& trace = policy == 0 ? c.native_clearance : c.proposed_clearance;
    std::vector<Pt> pts;
    for (std::size_t i = 0; i < trace.size(); ++i) {
      pts.push_back(std::isfinite(trace[i]) ? Pt{tx(static_cast<double>(i) * dt), vy(trace[i])}
                                            : Pt{std::nan(""), std::nan("")});
    }
    path(o, pts, kPolicyColor[policy], 1.6, "");
    const double lx = kPlotRight + 16, ly = kPlotTop + 16 + 22.0 * policy;
    line(o, lx, ly - 4, lx + 22, ly - 4,
         std::string("stroke=\"") + kPolicyColor[policy] + "\" stroke-width=\"2\"");
    text(o, lx + 28, ly, "font-size=\"12\"", kPolicyName[policy]);
  }
}

}  // namespace

std::string closed_loop_case_svg(const ClosedLoopCase& c, double frame_seconds) {
  require(std::isfinite(frame_seconds) && frame_seconds > 0, "frame_seconds",
          "must be finite and > 0");
  std::size_t closest = static_cast<std::size_t>(-1);
  if (c.closest_agent >= 0) {
    const std::size_t n =
        std::min({c.agent_ids.size(), c.agent_poses.size(), c.agent_boxes.size()});
    for (std::size_t i = 0; i < n; ++i) {
      if (c.agent_ids[i] == c.closest_agent) {
        closest = i;
        break;
      }
    }
  }
  const Pose* closest_pose = closest < c.agent_poses.size() && is_valid(c.agent_poses[closest])
                                 ? &c.agent_poses[closest]
                                 : nullptr;
  const Window w = fit_window(c, closest_pose);

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
    << "\" viewBox=\"0 0 " << kWidth << " " << kHeight
    << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"13\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<defs>\n";
  for (int policy = 0; policy < 2; ++policy) {
    o << "<clipPath id=\"clip-" << kPolicyId[policy] << "\"><rect x=\"" << f(kPanelLeft[policy])
      << "\" y=\"" << f(kPanelTop) << "\" width=\"" << f(kPanel) << "\" height=\"" << f(kPanel)
      << "\"/></clipPath>\n";
  }
  o << "</defs>\n";
  text(o, kWidth / 2, 28, "text-anchor=\"middle\" font-size=\"15\"",
       escape(capitalized(c.kind)) + " case — " + escape(c.session));
  for (int policy = 0; policy < 2; ++policy) draw_panel(o, c, policy, w, closest);
  text(o, kWidth / 2, kPanelTop + kPanel + 44,
       "text-anchor=\"middle\" font-size=\"11\" fill=\"#333\"",
       "Grey: agents at the frame. Red: the closest agent, solid: its logged motion after the "
       "frame. Ego path: faint before the frame, dashed after it.");
  draw_traces(o, c, frame_seconds);
  o << "</svg>\n";
  return o.str();
}

}  // namespace clearcert::replay
