#include "clearcert/held_out.hpp"

#include <vector>

#include "clearcert/error.hpp"

namespace clearcert {

HeldOutCertificates evaluate_held_out_certificates(std::span<const TestWindow> windows,
                                                   double q_hat, double rho,
                                                   const SessionBootstrap& bootstrap) {
  require(bootstrap.resamples > 0, "bootstrap.resamples", "must be positive");
  const std::vector<UnitCertificates> units = certify_units(windows, q_hat, rho);
  const CertificateMetrics m = tally_certificates(units);
  HeldOutCertificates out{m.coverage, {m.certificate_rate, {}}, m.false_certification};
  if (units.empty()) return out;
  std::vector<std::size_t> certified, counts;
  certified.reserve(units.size());
  counts.reserve(units.size());
  for (const UnitCertificates& u : units) {
    certified.push_back(u.certified);
    counts.push_back(u.windows);
  }
  out.certificate_rate = window_rate(certified, counts, bootstrap.resamples, bootstrap.seed);
  return out;
}

}  // namespace clearcert
