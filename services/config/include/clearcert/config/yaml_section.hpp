#pragma once
// A mapping of a YAML configuration whose keys must all be known. Reading through a section
// records each key it asks for; finish() rejects every other key, so that a typo in a
// configuration is an error naming it, never a silent default. Every error is an
// InvalidArgument naming the setting by its dotted path (`limits.max_batch_records`).

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <set>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert::config {

// True for a key that is there and not null (`key:` and `key: ~` count as absent).
bool present(const YAML::Node& node);

// The YAML document in `file`; a syntax error names the file, the line and the column.
YAML::Node load_yaml_file(const std::filesystem::path& file);

class YamlSection {
 public:
  // `path` is the section's dotted name ("" for the document itself, whose settings are then
  // named by their keys alone, or a prefix such as "config"). An absent node is an empty
  // section; anything but a mapping, or a mapping that sets a key twice, is an error.
  YamlSection(const YAML::Node& node, std::string path);

  // Sets `out` from the key if it is present; a value of another type is an error.
  template <typename T>
  void read(const char* key, T& out) {
    const YAML::Node value = lookup(key);
    if (!present(value)) return;
    if (!value.IsScalar()) throw InvalidArgument(field(key), "must be a single value");
    try {
      out = value.as<T>();
    } catch (const YAML::Exception&) {
      throw InvalidArgument(field(key), "has the wrong type (" + value.Scalar() + ")");
    }
  }

  // A file name, relative to `base` unless absolute; unchanged when the key is absent.
  void read_path(const char* key, std::filesystem::path& out, const std::filesystem::path& base);

  // The sub-mapping under `key` (empty when absent).
  YamlSection section(const char* key);

  // The raw node under `key`, for lists; the key counts as known.
  YAML::Node lookup(const char* key);

  // The dotted name of `key` in this section.
  std::string field(const std::string& key) const;

  // Throws for the first key that nothing read.
  void finish() const;

 private:
  YAML::Node node_;
  std::string path_;
  std::set<std::string> used_;
};

// `level`, one of spdlog's level names (trace, debug, info, warn, error, critical, off); else
// an error naming `field`. spdlog itself turns an unknown name into "off", which would silence
// even the error that stops the service.
void validate_log_level(const std::string& level, const std::string& field);

}  // namespace clearcert::config
