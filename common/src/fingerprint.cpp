#include "clearcert/fingerprint.hpp"

#include <openssl/evp.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "clearcert/error.hpp"

namespace clearcert {
namespace {

std::string number(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, end);
}

// Sorted "key=value\n" lines; keys and values are checked so that the text parses back. An
// extra setting is named as the field it came from (`extra.<key>`), a built-in one by its key.
class CanonicalText {
 public:
  explicit CanonicalText(std::map<std::string, std::string> extra = {})
      : fields_(std::move(extra)) {
    for (const auto& [key, value] : fields_) {
      const std::string field = std::string("extra.").append(key);
      require(key.find_first_of("=\n") == std::string::npos, field,
              "keys may not contain '=' or newlines");
      require(value.find('\n') == std::string::npos, field, "values may not contain newlines");
    }
  }

  void put(const std::string& key, std::string value) {
    require(value.find('\n') == std::string::npos, key, "values may not contain newlines");
    require(fields_.emplace(key, std::move(value)).second, "extra." + key,
            "collides with a built-in setting");
  }

  std::string str() const {
    std::string out;
    for (const auto& [key, value] : fields_) out += key + "=" + value + "\n";
    return out;
  }

 private:
  std::map<std::string, std::string> fields_;
};

std::string sha256_prefix(const std::string& text) {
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

}  // namespace

std::string canonical_serialization(const PlannerConfig& c) {
  require(c.horizon_steps > 0, "horizon_steps", "must be > 0");
  require(std::isfinite(c.step_seconds) && c.step_seconds > 0, "step_seconds",
          "must be finite and > 0");
  CanonicalText text(c.extra);
  text.put("eligibility", c.eligibility);
  text.put("horizon_steps", std::to_string(c.horizon_steps));
  text.put("native_selector", c.native_selector);
  text.put("predictor", c.predictor);
  text.put("proposal_generator", c.proposal_generator);
  text.put("sample_count", std::to_string(c.sample_count));
  text.put("step_seconds", number(c.step_seconds));
  return text.str();
}

std::string planner_fingerprint(const PlannerConfig& planner) {
  return sha256_prefix(canonical_serialization(planner));
}

std::string canonical_serialization(std::string_view planner, const EvaluationSettings& s) {
  validate_fingerprint(planner, "planner_fingerprint");
  validate(s.statistic);
  validate(s.selector);
  validate(s.margin);
  CanonicalText text;
  text.put("alpha", number(s.margin.alpha));
  text.put("padding.lateral", number(s.margin.padding.lateral));
  text.put("padding.longitudinal", number(s.margin.padding.longitudinal));
  text.put("planner", std::string(planner));
  text.put("selector.gate", number(s.selector.gate));
  text.put("selector.kind", selector_name(s.selector.kind));
  text.put("selector.progress_tolerance", number(s.selector.progress_tolerance));
  text.put("statistic", statistic_name(s.statistic));
  text.put("statistic.beta",
           s.statistic.kind == StatisticKind::kCvar ? number(s.statistic.beta) : std::string("-"));
  return text.str();
}

std::string pipeline_fingerprint(std::string_view planner, const EvaluationSettings& settings) {
  return sha256_prefix(canonical_serialization(planner, settings));
}

void validate_fingerprint(std::string_view fingerprint, const std::string& field) {
  require(!fingerprint.empty(), field, "must not be empty");
  bool hex = fingerprint.size() == 16;
  for (char ch : fingerprint) hex = hex && ((ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'));
  if (hex) return;
  std::string reason = "'";
  reason.append(fingerprint.substr(0, 64));
  reason.append("' is not a fingerprint (16 lowercase hex digits)");
  throw InvalidArgument(field, std::move(reason));
}

}  // namespace clearcert
