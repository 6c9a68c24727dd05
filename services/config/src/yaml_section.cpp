#include "clearcert/config/yaml_section.hpp"

#include <algorithm>
#include <array>
#include <string_view>

namespace clearcert::config {

bool present(const YAML::Node& node) { return node.IsDefined() && !node.IsNull(); }

YAML::Node load_yaml_file(const std::filesystem::path& file) {
  // yaml-cpp says only "bad file" for a file it cannot open.
  require(std::filesystem::exists(file), "config", file.string() + ": does not exist");
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw InvalidArgument("config", file.string() + ": " + e.what());
  }
}

YamlSection::YamlSection(const YAML::Node& node, std::string path)
    : node_(node), path_(std::move(path)) {
  require(!present(node_) || node_.IsMap(), path_.empty() ? "config" : path_,
          "must be a mapping of settings (key: value)");
  if (!present(node_)) return;
  // yaml-cpp keeps every copy of a repeated key and lookups find the first, so an override
  // appended to a file would be ignored.
  std::set<std::string> keys;
  for (const auto& item : node_) {
    const std::string key = item.first.Scalar();
    require(keys.insert(key).second, field(key), "is set twice");
  }
}

void YamlSection::read_path(const char* key, std::filesystem::path& out,
                            const std::filesystem::path& base) {
  std::string text;
  read(key, text);
  if (text.empty()) return;
  const std::filesystem::path p(text);
  out = p.is_absolute() ? p : base / p;
}

YamlSection YamlSection::section(const char* key) { return YamlSection(lookup(key), field(key)); }

YAML::Node YamlSection::lookup(const char* key) {
  used_.insert(key);
  // Through a const node: the non-const operator[] would insert the key as null.
  const YAML::Node& node = node_;
  if (!present(node)) return YAML::Node();
  return node[key];
}

std::string YamlSection::field(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void YamlSection::finish() const {
  if (!present(node_)) return;
  for (const auto& item : node_) {
    const std::string key = item.first.Scalar();
    require(used_.count(key) != 0, field(key), "is not a known setting");
  }
}

void validate_log_level(const std::string& level, const std::string& field) {
  // spdlog's names, and the short and long forms it also reads ("warning", "err").
  static constexpr std::array<std::string_view, 9> kLevels = {
      "trace", "debug", "info", "warn", "warning", "error", "err", "critical", "off"};
  require(std::find(kLevels.begin(), kLevels.end(), level) != kLevels.end(), field,
          "must be one of trace, debug, info, warn, error, critical, off (not \"" + level + "\")");
}

}  // namespace clearcert::config
