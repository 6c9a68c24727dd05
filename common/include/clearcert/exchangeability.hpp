// An on-line test of the exchangeability Theorem 1 rests on (docs/math.md, "Drift alarm").
//
// Each new unit score α is ranked against the bag of every score seen so far (the calibration
// scores, the new scores before it, and itself) by the randomised conformal p-value
//     p = (#{β in bag : β > α} + θ · #{β in bag : β = α}) / |bag|,   θ ~ U(0, 1),
// so that, when the scores are exchangeable, p₁, p₂, … are independent and uniform on (0, 1).
// The martingale bets on small p-values (scores larger than the calibration's: the certificate
// stops covering) with the power betting functions f_κ(p) = κ p^(κ−1), κ ∈ kBettingExponents,
// mixed by a Simple Jumper that moves a fraction J of the capital between them each step so
// that it recovers from a long exchangeable stretch. It starts at 1 and, under
// exchangeability, is a non-negative martingale: by Ville's inequality
//     P(sup_n M_n ≥ 1/δ) ≤ δ.
// Pure and deterministic: θ comes from the caller (a hash of the unit, for reproducibility).
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <vector>

namespace clearcert {

// κ = 1 is the "no bet" state (f ≡ 1); smaller κ bet harder on small p-values.
inline constexpr std::array<double, 4> kBettingExponents = {1.0, 0.75, 0.5, 0.25};

// p = (greater + θ · equal) / size; throws InvalidArgument unless θ ∈ (0, 1) (`theta`),
// equal ≥ 1 (`equal`: the bag includes the score itself) and greater + equal ≤ size (`size`,
// also where greater + equal would overflow a std::size_t).
double conformal_p_value(std::size_t greater, std::size_t equal, std::size_t size, double theta);

class ConformalTestMartingale {
 public:
  // The capital as log M_n and each betting function's share of it (the shares sum to 1):
  // M_n grows without bound after a change, and its logarithm does not overflow.
  struct Capital {
    double log_value = 0;
    std::array<double, kBettingExponents.size()> shares{};
  };

  // `calibration_scores` may be in any order and may be empty; a NaN is an InvalidArgument
  // naming it (`calibration_scores[i]`). jump_rate J ∈ [0, 1] (`jump_rate`).
  ConformalTestMartingale(std::span<const double> calibration_scores, double jump_rate);

  // Adds one new unit score with its tie-breaking θ ∈ (0, 1); returns its p-value. Throws
  // InvalidArgument for a NaN `score` or a `theta` outside (0, 1), leaving the state as it was.
  double update(double score, double theta);

  // Restores a state saved as (scores added so far in order, capital): the p-values are not
  // recomputed, only the bag is rebuilt, so a restart needs no θ. Throws InvalidArgument, leaving
  // the state as it was, for a NaN score (`added_scores[i]`), a NaN `capital.log_value`, a share
  // that is not finite and >= 0 (`capital.shares[k]`), or shares that are all 0
  // (`capital.shares`).
  void restore(std::span<const double> added_scores, const Capital& capital);

  double value() const;  // M_n (+inf once log M_n exceeds what a double holds)
  double log_value() const { return capital_.log_value; }
  const Capital& capital() const { return capital_; }
  std::size_t added() const { return added_; }
  std::size_t bag_size() const { return bag_.size(); }

 private:
  void insert(double score);

  std::vector<double> bag_;  // ascending
  Capital capital_;
  double jump_rate_;
  std::size_t added_ = 0;
};

// δ ∈ (0, 1); the alarm threshold 1/δ.
double alarm_threshold(double delta);

}  // namespace clearcert
