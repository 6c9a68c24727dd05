#include "clearcert/fingerprint.hpp"

#include <openssl/evp.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "clearcert/error.hpp"

namespace clearcert {
namespace {

std::string number(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, end);
}

}  // namespace

std::string canonical_serialization(const PipelineConfig& c) {
  validate(c.statistic);
  validate(c.selector);
  validate_padding(c.padding);
  validate_alpha(c.alpha);
  require(c.horizon_steps > 0, "horizon_steps", "must be > 0");
  require(std::isfinite(c.step_seconds) && c.step_seconds > 0, "step_seconds",
          "must be finite and > 0");
  std::map<std::string, std::string> fields = c.extra;
  const auto put = [&fields](const std::string& key, std::string value) {
    require(fields.emplace(key, std::move(value)).second, "extra." + key,
            "collides with a built-in setting");
  };
  put("alpha", number(c.alpha));
  put("eligibility", c.eligibility);
  put("horizon_steps", std::to_string(c.horizon_steps));
  put("padding.lateral", number(c.padding.lateral));
  put("padding.longitudinal", number(c.padding.longitudinal));
  put("predictor", c.predictor);
  put("proposal_generator", c.proposal_generator);
  put("sample_count", std::to_string(c.sample_count));
  put("selector.gate", number(c.selector.gate));
  put("selector.kind", selector_name(c.selector.kind));
  put("selector.progress_tolerance", number(c.selector.progress_tolerance));
  put("statistic", statistic_name(c.statistic));
  put("statistic.beta",
      c.statistic.kind == StatisticKind::kCvar ? number(c.statistic.beta) : std::string("-"));
  put("step_seconds", number(c.step_seconds));
  std::string out;
  for (const auto& [key, value] : fields) {
    require(key.find_first_of("=\n") == std::string::npos, "extra." + key,
            "keys may not contain '=' or newlines");
    require(value.find('\n') == std::string::npos, key, "values may not contain newlines");
    out += key + "=" + value + "\n";
  }
  return out;
}

std::string pipeline_fingerprint(const PipelineConfig& config) {
  const std::string text = canonical_serialization(config);
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int size = 0;
  if (EVP_Digest(text.data(), text.size(), digest.data(), &size, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256 failed");
  }
  std::string hex;
  char byte[3];
  for (unsigned int i = 0; i < 8; ++i) {
    std::snprintf(byte, sizeof byte, "%02x", digest[i]);
    hex += byte;
  }
  return hex;
}

}  // namespace clearcert
