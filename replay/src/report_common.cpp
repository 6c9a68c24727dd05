#include "report_common.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "clearcert/error.hpp"
#include "format.hpp"

namespace clearcert::replay {

ordered_json data_source_json(const DataSource& data) {
  ordered_json j = {{"source", data.source}};
  if (data.simulated()) {
    j["sumo_version"] = data.sumo_version;
    j["seed"] = data.seed ? ordered_json(*data.seed) : ordered_json();
  }
  return j;
}

ordered_json number(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

ordered_json proportion(const Proportion& p) {
  return {{"value", p.value},
          {"successes", p.successes},
          {"trials", p.trials},
          {"wilson95", {p.lower, p.upper}}};
}

ordered_json table_json(const std::vector<TableRow>& rows) {
  ordered_json out = ordered_json::array();
  for (const auto& r : rows) {
    out.push_back({{"statistic", r.statistic},
                   {"eta", r.eta},
                   {"q_hat", number(r.q_hat)},
                   {"q_hat_infinite", std::isinf(r.q_hat)},
                   // ≥ 1 − η, or below it by no more than its sampling error (Wilson 95 %).
                   {"coverage_at_target", r.metrics.coverage.value >= 1.0 - r.eta},
                   {"coverage_within_sampling_error", r.metrics.coverage.upper >= 1.0 - r.eta},
                   {"coverage", r.metrics.coverage.value},
                   {"cert_rate", r.metrics.certificate_rate.value},
                   {"unit_fc", r.metrics.false_certification.value},
                   {"n_calibration", r.n_calibration},
                   {"n_test", r.n_test},
                   {"test_windows", r.test_windows},
                   {"coverage_detail", proportion(r.metrics.coverage)},
                   {"cert_rate_detail", proportion(r.metrics.certificate_rate)},
                   {"unit_fc_detail", proportion(r.metrics.false_certification)}});
  }
  return out;
}

void write_atomically(const std::filesystem::path& path, const std::string& content) {
  std::string name = path.filename().string();
  name.insert(name.begin(), '.');
  name += ".tmp";
  const auto tmp = path.parent_path() / name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    require(out.good(), "out", std::string("cannot write ") + tmp.string());
    out << content;
    out.close();
    require(!out.fail(), "out", std::string("cannot write ") + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

ordered_json repeated_splits_json(std::span<const RepeatedSplits> rows) {
  ordered_json rep = ordered_json::array();
  for (const auto& s : rows) {
    rep.push_back({{"statistic", s.statistic},
                   {"eta", s.eta},
                   {"splits", s.splits},
                   {"mean_coverage", s.mean_coverage},
                   {"sd_coverage", s.sd_coverage},
                   {"min_coverage", s.min_coverage},
                   {"max_coverage", s.max_coverage},
                   {"share_below_target", s.below_target},
                   {"bounds", {s.lower_bound, s.upper_bound}},
                   {"mean_q_hat", number(s.mean_q_hat)}});
  }
  return rep;
}

std::string repeated_splits_markdown(std::span<const RepeatedSplits> rows) {
  std::ostringstream o;
  o << "| Statistic | η | Mean cov. | SD | Min | Max | Share < 1 − η | Bounds | Mean q̂ [m] |\n";
  o << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : rows) {
    o << "| " << s.statistic << " | " << format::fixed(s.eta, 2) << " | "
      << format::fixed(s.mean_coverage, 4) << " | " << format::fixed(s.sd_coverage, 4) << " | "
      << format::fixed(s.min_coverage, 3) << " | " << format::fixed(s.max_coverage, 3) << " | "
      << format::fixed(s.below_target, 3) << " | [" << format::fixed(s.lower_bound, 4) << ", "
      << format::fixed(s.upper_bound, 4) << "] | " << format::fixed(s.mean_q_hat, 3) << " |\n";
  }

  return o.str();
}

}  // namespace clearcert::replay
