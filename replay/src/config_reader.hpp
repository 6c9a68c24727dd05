// The JSON reading shared by the replay's config loaders (internal): a reader of one object
// that rejects unknown keys and wrong types, naming "config.<path>".
#pragma once

#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/replay/config.hpp"

namespace clearcert::replay {

using nlohmann::json;

// Reads the members of one JSON object into fields, rejecting unknown keys and wrong types.
class Reader {
 public:
  Reader(const json& object, std::string path) : object_(object), path_(std::move(path)) {
    require(object_.is_object(), path_.empty() ? "config" : path_, "must be a JSON object");
  }
  ~Reader() = default;

  template <typename T>
  Reader& field(const char* name, T& value) {
    known_.insert(name);
    auto it = object_.find(name);
    if (it == object_.end()) return *this;
    const std::string where = key(name);
    try {
      if constexpr (std::is_same_v<T, bool>) {
        require(it->is_boolean(), where, "must be true or false");
      } else if constexpr (std::is_arithmetic_v<T>) {
        require(it->is_number(), where, "must be a number");
        if constexpr (std::is_unsigned_v<T>) {
          require(it->is_number_unsigned(), where, "must be a non-negative integer");
        }
      }
      value = it->get<T>();
    } catch (const json::exception& e) {
      throw InvalidArgument(where, std::string("wrong type: ") + e.what());
    }
    return *this;
  }
  template <typename F>
  Reader& object(const char* name, F&& read) {
    known_.insert(name);
    auto it = object_.find(name);
    if (it != object_.end()) read(Reader(*it, key(name)));
    return *this;
  }
  void known(const char* name) { known_.insert(name); }
  void done() const {
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      require(known_.count(it.key()) > 0, key(it.key().c_str()), "unknown setting");
    }
  }
  std::string key(const char* name) const {
    return (path_.empty() ? "config." : path_ + ".") + name;
  }

 private:
  const json& object_;
  std::string path_;
  std::set<std::string> known_;
};

// Runs `check`, a validator that names its own fields ("alpha", "statistic.beta",
// "tracking.substeps"), and names what it rejects by the setting the user wrote: `path` in place
// of the validator's prefix `own` ("margin.alpha", "etas[0]", "closed_loop.vehicle.substeps").
template <typename F>
void validate_at(const std::string& path, std::string_view own, F&& check) {
  try {
    check();
  } catch (const InvalidArgument& e) {
    if (!std::string_view(e.field()).starts_with(own)) throw;
    throw InvalidArgument(path + e.field().substr(own.size()), e.reason());
  }
}

inline void read_statistics(const json& j, std::vector<Statistic>& out, const std::string& where) {
  require(j.is_array() && !j.empty(), where, "must be a non-empty list of names");
  out.clear();
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string at = where + "[" + std::to_string(i) + "]";
    require(j[i].is_string(), at, "must be a name like \"cvar0.30\"");
    validate_at(at, "statistic", [&] { out.push_back(parse_statistic(j[i].get<std::string>())); });
  }
}

// Throws InvalidArgument("config", …) when the file cannot be read or is not JSON.
json read_json_file(const std::filesystem::path& file);

// load_config on parsed JSON; `other_keys` are root keys another loader reads (not errors).
ReplayConfig read_replay_config(const json& j, const ReplayConfig& base,
                                std::initializer_list<const char*> other_keys);

}  // namespace clearcert::replay
