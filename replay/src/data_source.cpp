#include "clearcert/replay/data_source.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay {

std::string DataSource::describe() const {
  if (!simulated()) return "recorded traffic";
  // A world.json without a version (written by hand, or truncated) must not print "SUMO )".
  const std::string version = sumo_version.empty() ? "version unknown" : sumo_version;
  return "simulated traffic (SUMO " + version +
         (seed ? ", seed " + std::to_string(*seed) : std::string()) + ")";
}

namespace {

// nlohmann's what() without its "[json.exception.parse_error.101] " tag.
std::string untagged(const std::string& what) {
  const auto close = what.find("] ");
  return what.rfind("[json.exception.", 0) == 0 && close != std::string::npos
             ? what.substr(close + 2)
             : what;
}

// A world.json's fields the replay reads, each checked by name: a damaged or hand-written one
// is an error naming the file and the field, not the JSON library's text.
DataSource read_world_json(const std::filesystem::path& manifest) {
  const std::string file = manifest.string();
  std::ifstream in(manifest, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) throw TrackFileError(file, 0, "", "cannot be read");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw TrackFileError(file, 0, "", "not valid JSON: " + untagged(e.what()));
  }
  if (!j.is_object()) {
    throw TrackFileError(file, 0, "",
                         std::string("must be a JSON object, is ").append(j.type_name()));
  }
  auto wrong = [&](const char* field, const char* must) {
    throw TrackFileError(file, 0, field,
                         std::string(must).append(", is ").append(j.at(field).type_name()));
  };
  DataSource s;
  if (!j.contains("source")) throw TrackFileError(file, 0, "source", "missing");
  if (!j.at("source").is_string()) wrong("source", "must be a string");
  s.source = j.at("source").get<std::string>();
  if (j.contains("sumo_version")) {
    if (!j.at("sumo_version").is_string()) wrong("sumo_version", "must be a string");
    s.sumo_version = j.at("sumo_version").get<std::string>();
  }
  if (j.contains("seed")) {
    if (!j.at("seed").is_number_unsigned()) wrong("seed", "must be a non-negative integer");
    s.seed = j.at("seed").get<std::uint64_t>();
  }
  return s;
}

}  // namespace

DataSource describe_data(const std::filesystem::path& data_dir) {
  std::error_code ec;
  auto dir = std::filesystem::weakly_canonical(data_dir, ec);
  if (ec) dir = std::filesystem::absolute(data_dir);
  for (; !dir.empty(); dir = dir.parent_path()) {
    const auto manifest = dir / "world.json";
    if (std::filesystem::is_regular_file(manifest)) return read_world_json(manifest);
    if (dir == dir.parent_path()) break;
  }
  return {};
}

}  // namespace clearcert::replay
