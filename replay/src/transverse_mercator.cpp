#include "clearcert/replay/transverse_mercator.hpp"

#include <array>
#include <cmath>
#include <numbers>

namespace clearcert::replay {
namespace {

constexpr double kA = 6378137.0;            // WGS84 semi-major axis
constexpr double kF = 1.0 / 298.257223563;  // WGS84 flattening
constexpr double kK0 = 0.9996;              // UTM scale on the central meridian
constexpr double kFalseEasting = 500000.0;

struct Series {
  double e;       // first eccentricity
  double radius;  // rectifying radius A
  std::array<double, 4> alpha;
};

Series make_series() {
  const double n = kF / (2 - kF);
  const double n2 = n * n, n3 = n2 * n, n4 = n3 * n;
  Series s{};
  s.e = std::sqrt(kF * (2 - kF));
  s.radius = kA / (1 + n) * (1 + n2 / 4 + n4 / 64);
  // Karney (2011), eq. 35, to n⁴.
  s.alpha = {n / 2 - 2 * n2 / 3 + 5 * n3 / 16 + 41 * n4 / 180,
             13 * n2 / 48 - 3 * n3 / 5 + 557 * n4 / 1440, 61 * n3 / 240 - 103 * n4 / 140,
             49561 * n4 / 161280};
  return s;
}

const Series& series() {
  static const Series s = make_series();
  return s;
}

}  // namespace

Eigen::Vector2d utm_project(double lat_deg, double lon_deg, int zone) {
  const Series& s = series();
  constexpr double kDeg = std::numbers::pi / 180;
  const double phi = lat_deg * kDeg;
  const double lambda = (lon_deg - (6.0 * zone - 183.0)) * kDeg;
  // Conformal latitude (Karney eqs. 7–9), then the Gauss–Schreiber coordinates ξ', η' (eq. 10).
  const double tau = std::tan(phi);
  const double sigma = std::sinh(s.e * std::atanh(s.e * tau / std::hypot(1.0, tau)));
  const double tau_prime = tau * std::hypot(1.0, sigma) - sigma * std::hypot(1.0, tau);
  const double xi_prime = std::atan2(tau_prime, std::cos(lambda));
  const double eta_prime = std::asinh(std::sin(lambda) / std::hypot(tau_prime, std::cos(lambda)));
  double xi = xi_prime, eta = eta_prime;
  for (int j = 1; j <= 4; ++j) {  // eq. 11
    xi += s.alpha[j - 1] * std::sin(2 * j * xi_prime) * std::cosh(2 * j * eta_prime);
    eta += s.alpha[j - 1] * std::cos(2 * j * xi_prime) * std::sinh(2 * j * eta_prime);
  }
  return {kFalseEasting + kK0 * s.radius * eta, kK0 * s.radius * xi};
}

LocalProjector::LocalProjector(double origin_lat_deg, double origin_lon_deg, int zone)
    : zone_(zone), origin_(utm_project(origin_lat_deg, origin_lon_deg, zone)) {}

Eigen::Vector2d LocalProjector::operator()(double lat_deg, double lon_deg) const {
  return utm_project(lat_deg, lon_deg, zone_) - origin_;
}

}  // namespace clearcert::replay
