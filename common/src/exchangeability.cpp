#include "clearcert/exchangeability.hpp"

#include <algorithm>
#include <cmath>

#include "clearcert/error.hpp"
#include "field.hpp"

namespace clearcert {

double conformal_p_value(std::size_t greater, std::size_t equal, std::size_t size, double theta) {
  require(theta > 0 && theta < 1, "theta", "must be in (0, 1)");
  require(equal >= 1, "equal", "must count the score itself");
  // Compared without the sum, which wraps around for counts near SIZE_MAX.
  require(greater <= size && equal <= size - greater, "size", "must be at least greater + equal");
  return (static_cast<double>(greater) + theta * static_cast<double>(equal)) /
         static_cast<double>(size);
}

ConformalTestMartingale::ConformalTestMartingale(std::span<const double> calibration_scores,
                                                 double jump_rate)
    : bag_(calibration_scores.begin(), calibration_scores.end()), jump_rate_(jump_rate) {
  require(jump_rate >= 0 && jump_rate <= 1, "jump_rate", "must be in [0, 1]");
  for (std::size_t i = 0; i < bag_.size(); ++i) {
    require(!std::isnan(bag_[i]), detail::element("calibration_scores", i), "must not be NaN");
  }
  std::sort(bag_.begin(), bag_.end());
  capital_.shares.fill(1.0 / static_cast<double>(kBettingExponents.size()));
}

void ConformalTestMartingale::insert(double score) {
  bag_.insert(std::upper_bound(bag_.begin(), bag_.end(), score), score);
  ++added_;
}

double ConformalTestMartingale::update(double score, double theta) {
  require(!std::isnan(score), "score", "must not be NaN");
  require(theta > 0 && theta < 1, "theta", "must be in (0, 1)");  // before the bag changes
  insert(score);
  const auto [first, last] = std::equal_range(bag_.begin(), bag_.end(), score);
  const double p = conformal_p_value(static_cast<std::size_t>(bag_.end() - last),
                                     static_cast<std::size_t>(last - first), bag_.size(), theta);
  // Simple Jumper: a share J of the capital is spread evenly over the betting functions, then
  // each share is multiplied by its bet f_κ(p) = κ p^(κ−1), whose integral over (0, 1) is 1.
  constexpr double kStates = static_cast<double>(kBettingExponents.size());
  double total = 0;
  for (std::size_t k = 0; k < kBettingExponents.size(); ++k) {
    const double kappa = kBettingExponents[k];
    const double share = (1 - jump_rate_) * capital_.shares[k] + jump_rate_ / kStates;
    capital_.shares[k] = share * kappa * std::pow(p, kappa - 1);
    total += capital_.shares[k];
  }
  for (double& share : capital_.shares) share /= total;
  capital_.log_value += std::log(total);
  return p;
}

void ConformalTestMartingale::restore(std::span<const double> added_scores,
                                      const Capital& capital) {
  // Everything is checked before the bag changes: a rejected state leaves the martingale as it
  // was.
  for (std::size_t i = 0; i < added_scores.size(); ++i) {
    require(!std::isnan(added_scores[i]), detail::element("added_scores", i), "must not be NaN");
  }
  require(!std::isnan(capital.log_value), "capital.log_value", "must not be NaN");
  double total = 0;
  for (std::size_t k = 0; k < capital.shares.size(); ++k) {
    require(std::isfinite(capital.shares[k]) && capital.shares[k] >= 0,
            detail::element("capital.shares", k), "must be finite and >= 0");
    total += capital.shares[k];
  }
  require(total > 0, "capital.shares", "must not all be 0");
  for (double s : added_scores) insert(s);
  capital_ = capital;
}

double ConformalTestMartingale::value() const { return std::exp(capital_.log_value); }

double alarm_threshold(double delta) {
  require(std::isfinite(delta) && delta > 0 && delta < 1, "delta", "must be in (0, 1)");
  return 1 / delta;
}

}  // namespace clearcert
