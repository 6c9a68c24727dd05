// coverage.svg, drawn by hand: a small fixed-layout chart, so no plotting dependency.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "clearcert/replay/report.hpp"

namespace clearcert::replay {
namespace {

constexpr double kWidth = 720, kHeight = 500;
constexpr double kLeft = 80, kRight = 190, kTop = 50, kBottom = 70;
constexpr double kLo = 0.4, kHi = 1.0;  // both axes

double px(double v) { return kLeft + (v - kLo) / (kHi - kLo) * (kWidth - kLeft - kRight); }
double py(double v) {
  return kHeight - kBottom - (v - kLo) / (kHi - kLo) * (kHeight - kTop - kBottom);
}

std::string f(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"};

void marker(std::ostringstream& o, std::size_t series, double x, double y, const char* color) {
  switch (series % 3) {
    case 0:
      o << "<circle cx=\"" << f(x) << "\" cy=\"" << f(y) << "\" r=\"4.5\" fill=\"" << color
        << "\"/>\n";
      break;
    case 1:
      o << "<rect x=\"" << f(x - 4) << "\" y=\"" << f(y - 4)
        << "\" width=\"8\" height=\"8\" fill=\"" << color << "\"/>\n";
      break;
    default:
      o << "<polygon points=\"" << f(x) << "," << f(y - 5) << " " << f(x - 5) << "," << f(y + 4)
        << " " << f(x + 5) << "," << f(y + 4) << "\" fill=\"" << color << "\"/>\n";
  }
}

}  // namespace

std::string coverage_svg(const StudyResult& r) {
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
    << "\" viewBox=\"0 0 " << kWidth << " " << kHeight
    << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"13\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"" << f((kLeft + kWidth - kRight) / 2)
    << "\" y=\"28\" text-anchor=\"middle\" "
       "font-size=\"15\">Exact clearance coverage vs target ("
    << r.split.test.size() << " test sessions)</text>\n";
  // Grid, ticks and labels.
  for (int i = 0; i <= 6; ++i) {
    const double v = kLo + 0.1 * i;
    char label[8];
    std::snprintf(label, sizeof label, "%.1f", v);
    o << "<line x1=\"" << f(px(v)) << "\" y1=\"" << f(py(kLo)) << "\" x2=\"" << f(px(v))
      << "\" y2=\"" << f(py(kHi)) << "\" stroke=\"#e5e5e5\"/>\n";
    o << "<line x1=\"" << f(px(kLo)) << "\" y1=\"" << f(py(v)) << "\" x2=\"" << f(px(kHi))
      << "\" y2=\"" << f(py(v)) << "\" stroke=\"#e5e5e5\"/>\n";
    o << "<text x=\"" << f(px(v)) << "\" y=\"" << f(py(kLo) + 20) << "\" text-anchor=\"middle\">"
      << label << "</text>\n";
    o << "<text x=\"" << f(px(kLo) - 8) << "\" y=\"" << f(py(v) + 4) << "\" text-anchor=\"end\">"
      << label << "</text>\n";
  }
  o << "<rect x=\"" << f(px(kLo)) << "\" y=\"" << f(py(kHi)) << "\" width=\""
    << f(px(kHi) - px(kLo)) << "\" height=\"" << f(py(kLo) - py(kHi))
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  o << "<line x1=\"" << f(px(kLo)) << "\" y1=\"" << f(py(kLo)) << "\" x2=\"" << f(px(kHi))
    << "\" y2=\"" << f(py(kHi)) << "\" stroke=\"#555\" stroke-dasharray=\"6,4\"/>\n";
  o << "<text x=\"" << f((px(kLo) + px(kHi)) / 2) << "\" y=\"" << f(kHeight - 22)
    << "\" text-anchor=\"middle\">Target coverage 1 − η</text>\n";
  o << "<text transform=\"translate(24," << f((py(kLo) + py(kHi)) / 2)
    << ") rotate(-90)\" text-anchor=\"middle\">Exact coverage on test sessions</text>\n";
  // Series, each nudged sideways so the Wilson bars do not hide each other.
  const std::size_t n = r.statistics.size();
  for (std::size_t s = 0; s < n; ++s) {
    const char* color = kColors[s % 5];
    const double nudge = (static_cast<double>(s) - (n - 1) / 2.0) * 5.0;
    std::string path;
    for (const auto& c : r.curve) {
      if (c.statistic != r.statistics[s]) continue;
      const double x = px(1.0 - c.eta) + nudge;
      const double y = py(std::max(kLo, c.coverage.value));
      o << "<line x1=\"" << f(x) << "\" y1=\"" << f(py(std::max(kLo, c.coverage.lower)))
        << "\" x2=\"" << f(x) << "\" y2=\"" << f(py(std::min(kHi, c.coverage.upper)))
        << "\" stroke=\"" << color << "\" stroke-width=\"1.5\"/>\n";
      for (double v : {c.coverage.lower, c.coverage.upper}) {
        o << "<line x1=\"" << f(x - 3) << "\" y1=\"" << f(py(std::clamp(v, kLo, kHi))) << "\" x2=\""
          << f(x + 3) << "\" y2=\"" << f(py(std::clamp(v, kLo, kHi))) << "\" stroke=\"" << color
          << "\" stroke-width=\"1.5\"/>\n";
      }
      path += path.empty() ? "M" : " L";
      path += f(x);
      path += ',';
      path += f(y);
      marker(o, s, x, y, color);
    }
    o << "<path d=\"" << path << "\" fill=\"none\" stroke=\"" << color
      << "\" stroke-width=\"1.2\" opacity=\"0.7\"/>\n";
    // Legend.
    const double lx = kWidth - kRight + 20, ly = kTop + 20 + 24.0 * s;
    marker(o, s, lx + 8, ly - 4, color);
    o << "<text x=\"" << f(lx + 22) << "\" y=\"" << f(ly) << "\">" << r.statistics[s]
      << "</text>\n";
  }
  const double ly = kTop + 20 + 24.0 * n;
  o << "<line x1=\"" << f(kWidth - kRight + 20) << "\" y1=\"" << f(ly - 4) << "\" x2=\""
    << f(kWidth - kRight + 36) << "\" y2=\"" << f(ly - 4)
    << "\" stroke=\"#555\" stroke-dasharray=\"6,4\"/>\n";
  o << "<text x=\"" << f(kWidth - kRight + 42) << "\" y=\"" << f(ly) << "\">target</text>\n";
  o << "<text x=\"" << f(kWidth - kRight + 20) << "\" y=\"" << f(ly + 24)
    << "\" font-size=\"11\">bars: Wilson 95 %</text>\n";
  o << "</svg>\n";
  return o.str();
}

}  // namespace clearcert::replay
