// The closed-loop case figure on hand-made cases: a straight-road case with a clearance gap,
// a collision and a far frame (captions, reference lines, clip note, escaping, no non-finite
// text, determinism), and an empty case (no agents, no finite clearance) that must still
// give a well-formed figure.
#include "clearcert/replay/closed_loop_svg.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "clearcert/error.hpp"

namespace clearcert::replay {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::size_t count(const std::string& haystack, const std::string& needle) {
  std::size_t n = 0;
  for (auto at = haystack.find(needle); at != std::string::npos;
       at = haystack.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

void expect_well_formed(const std::string& svg) {
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  ASSERT_GE(svg.size(), 7u);
  EXPECT_EQ(svg.substr(svg.size() - 7), "</svg>\n");
  EXPECT_EQ(count(svg, "<svg"), 1u);
  EXPECT_EQ(count(svg, "<g"), count(svg, "</g>"));
  EXPECT_EQ(count(svg, "<text"), count(svg, "</text>"));
  EXPECT_EQ(count(svg, "<clipPath"), count(svg, "</clipPath>"));
  for (const char* bad : {"nan", "NaN", "inf", "Inf", "-0.0 "}) {
    EXPECT_EQ(svg.find(bad), std::string::npos) << bad;
  }
}

// Two egos driving +x along parallel lanes, an agent crossing ahead of them; 40 frames, the
// illustrated one at 20 (t = 2.0 s).
ClosedLoopCase straight_case() {
  ClosedLoopCase c;
  c.kind = "intervention";
  c.session = "site_A&B<7>\"x'";
  c.frame = 20;
  c.ego_box = {4.5, 1.8};
  for (int i = 0; i < 40; ++i) {
    c.native_path.push_back({1.0 * i, 0.0, 0.0});
    c.proposed_path.push_back({0.8 * i, 0.5, 0.05});
  }
  c.native_clearance.assign(40, 3.0);
  c.proposed_clearance.assign(40, 4.0);
  c.native_clearance[20] = 0.734;
  c.proposed_clearance[20] = 1.256;
  for (int i = 5; i < 9; ++i) c.native_clearance[i] = kInf;  // agent absent: a gap
  c.native_clearance[25] = -0.4;                             // contact
  c.proposed_clearance[2] = 40.0;                            // above the 15 m clip
  c.agent_poses = {{24.0, 6.0, -1.5708}, {-10.0, 3.0, 0.0}};
  c.agent_boxes = {{4.0, 1.9}, {4.2, 1.8}};
  c.agent_ids = {17, 3};
  c.closest_agent = 17;
  for (int k = 1; k <= 10; ++k) c.closest_future.push_back({24.0, 6.0 - 0.8 * k, -1.5708});
  c.score = 0.52;
  return c;
}

TEST(ClosedLoopSvg, StraightCase) {
  const std::string svg = closed_loop_case_svg(straight_case());
  expect_well_formed(svg);
  EXPECT_NE(svg.find(">Native</text>"), std::string::npos);
  EXPECT_NE(svg.find(">Intervention (proposed)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">d* = 0.73 m</text>"), std::string::npos);
  EXPECT_NE(svg.find(">d* = 1.26 m</text>"), std::string::npos);
  EXPECT_NE(svg.find("class=\"contact\""), std::string::npos);
  EXPECT_NE(svg.find(">contact 0 m</text>"), std::string::npos);
  EXPECT_NE(svg.find("class=\"threshold\""), std::string::npos);
  EXPECT_NE(svg.find(">1 m threshold</text>"), std::string::npos);
  EXPECT_NE(svg.find("class=\"frame\""), std::string::npos);
  EXPECT_NE(svg.find(">t = 2.0 s</text>"), std::string::npos);
  EXPECT_NE(svg.find("clipped at 15 m"), std::string::npos);
  EXPECT_NE(svg.find(">10 m</text>"), std::string::npos);
  EXPECT_NE(svg.find(">Intervention case — site_A&amp;B&lt;7&gt;&quot;x&apos;</text>"),
            std::string::npos);
  EXPECT_EQ(svg.find("A&B"), std::string::npos);
  EXPECT_EQ(count(svg, "fill=\"#d62728\""), 2u);  // the closest agent, in both panels
  EXPECT_EQ(count(svg, "fill=\"#9e9e9e\""), 2u);  // the other agent
  // The native trace has one gap: its path data starts a second run with "M".
  const auto native_trace = svg.rfind("stroke=\"#1f77b4\" stroke-width=\"1.6\"");
  ASSERT_NE(native_trace, std::string::npos);
  const auto d_start = svg.rfind("<path d=\"", native_trace);
  EXPECT_EQ(count(svg.substr(d_start, native_trace - d_start), "M"), 2u);
  EXPECT_EQ(svg, closed_loop_case_svg(straight_case()));
}

// The intervention rollout drove on after the native one ended: its trace after that frame
// is compared with nothing, and the figure says where the compared span ends. The audit read
// the longer trace crossing 0 m after it as the intervention's outcome.
TEST(ClosedLoopSvg, MarksWhereTheComparedSpanEnds) {
  ClosedLoopCase c = straight_case();
  c.native_clearance.resize(30);
  c.compared_frames = 30;
  const std::string svg = closed_loop_case_svg(c);
  expect_well_formed(svg);
  EXPECT_EQ(count(svg, "class=\"compared-end\""), 1u);
  EXPECT_EQ(count(svg, "class=\"not-compared\""), 1u);
  EXPECT_NE(svg.find(">native rollout ends: not compared after</text>"), std::string::npos);
  // At t = 2.9 s of 3.9 s: x = 70 + 2.9 / 3.9 · 630.
  EXPECT_NE(svg.find("x1=\"538.5\" y1=\"500.0\" x2=\"538.5\""), std::string::npos) << svg;

  c.proposed_clearance.resize(25);
  c.native_clearance.assign(40, 3.0);
  c.compared_frames = 25;
  EXPECT_NE(closed_loop_case_svg(c).find(">intervention rollout ends: not compared after</text>"),
            std::string::npos);
  // Both drove every frame: nothing to mark.
  c = straight_case();
  c.compared_frames = 40;
  EXPECT_EQ(closed_loop_case_svg(c).find("compared-end"), std::string::npos);
}

TEST(ClosedLoopSvg, NoClipNoteWhenTracesStayBelow15m) {
  ClosedLoopCase c = straight_case();
  c.proposed_clearance[2] = 4.0;
  EXPECT_EQ(closed_loop_case_svg(c).find("clipped"), std::string::npos);
}

TEST(ClosedLoopSvg, EmptyCase) {
  ClosedLoopCase c;
  c.kind = "minimum";
  c.session = "s&1";
  c.frame = 3;
  c.ego_box = {4.5, 1.8};
  c.native_path.assign(6, Pose{0.0, 0.0, 0.0});
  c.proposed_path.assign(6, Pose{0.0, 0.0, 0.0});
  c.native_clearance.assign(6, kInf);
  c.proposed_clearance.assign(6, kInf);
  std::string svg;
  ASSERT_NO_THROW(svg = closed_loop_case_svg(c));
  expect_well_formed(svg);
  EXPECT_EQ(count(svg, ">d* — no agent</text>"), 2u);
  EXPECT_NE(svg.find("class=\"contact\""), std::string::npos);
  EXPECT_NE(svg.find("class=\"threshold\""), std::string::npos);
  EXPECT_EQ(svg.find("fill=\"#d62728\""), std::string::npos);
  EXPECT_NE(svg.find("s&amp;1"), std::string::npos);

  // Nothing at all: empty paths and traces, a default-constructed case.
  ASSERT_NO_THROW(svg = closed_loop_case_svg(ClosedLoopCase{}));
  expect_well_formed(svg);
}

TEST(ClosedLoopSvg, RejectsBadFrameSeconds) {
  EXPECT_THROW(closed_loop_case_svg(straight_case(), 0.0), InvalidArgument);
  EXPECT_THROW(closed_loop_case_svg(straight_case(), kInf), InvalidArgument);
}

}  // namespace
}  // namespace clearcert::replay
