#include "clearcert/sumo/site.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "clearcert/error.hpp"

namespace clearcert::sumo {
namespace {

std::filesystem::path existing_file(const Site& site, const YAML::Node& node, const char* key,
                                    const std::string& manifest) {
  if (!node[key] || !node[key].IsScalar()) {
    throw InvalidArgument(manifest + ": " + key, "must name a file");
  }
  const auto file = site.directory / node[key].as<std::string>();
  if (!std::filesystem::is_regular_file(file)) {
    throw InvalidArgument(manifest + ": " + key, file.string() + " does not exist");
  }
  return file;
}

}  // namespace

Site load_site(const std::filesystem::path& directory) {
  const std::string manifest = (directory / "site.yaml").string();
  Site site;
  site.directory = std::filesystem::absolute(directory).lexically_normal();
  site.name = site.directory.filename().string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(manifest);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(manifest, e.what());
  }
  if (!root.IsMap()) throw InvalidArgument(manifest, "must be a mapping");
  for (const auto& entry : root) {
    const auto key = entry.first.as<std::string>();
    static const char* kKeys[] = {"kind",           "netconvert",   "additional",
                                  "warmup_seconds", "random_trips", "sumo_args"};
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return key == k; }) ==
        std::end(kKeys)) {
      throw InvalidArgument(manifest + ": " + key, "unknown key");
    }
  }
  site.kind = root["kind"] ? root["kind"].as<std::string>() : site.name;
  site.netconvert_config = existing_file(site, root, "netconvert", manifest);
  site.additional = existing_file(site, root, "additional", manifest);
  if (root["warmup_seconds"]) {
    try {
      site.warmup_seconds = root["warmup_seconds"].as<double>();
    } catch (const YAML::Exception&) {
      throw InvalidArgument(manifest + ": warmup_seconds", "must be a number");
    }
    if (!std::isfinite(site.warmup_seconds) || site.warmup_seconds < 0) {
      throw InvalidArgument(manifest + ": warmup_seconds", "must be a non-negative number");
    }
  }
  for (auto [key, list] : {std::pair{"random_trips", &site.random_trips_args},
                           std::pair{"sumo_args", &site.sumo_args}}) {
    const auto args = root[key];
    if (!args) continue;
    if (!args.IsSequence()) throw InvalidArgument(manifest + ": " + key, "must be a list");
    for (const auto& a : args) list->push_back(a.as<std::string>());
  }
  return site;
}

std::vector<Site> load_sites(const std::filesystem::path& sites_root) {
  if (!std::filesystem::is_directory(sites_root)) {
    throw InvalidArgument("sites_root", sites_root.string() + " is not a directory");
  }
  std::vector<std::filesystem::path> dirs;
  for (const auto& entry : std::filesystem::directory_iterator(sites_root)) {
    if (entry.is_directory() && std::filesystem::exists(entry.path() / "site.yaml")) {
      dirs.push_back(entry.path());
    }
  }
  std::sort(dirs.begin(), dirs.end());
  std::vector<Site> sites;
  for (const auto& d : dirs) sites.push_back(load_site(d));
  if (sites.empty()) {
    throw InvalidArgument("sites_root", sites_root.string() + " holds no site.yaml");
  }
  return sites;
}

std::filesystem::path default_sites_root() {
  if (const char* env = std::getenv("CLEARCERT_SUMO_SITES"); env && *env) return env;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share/clearcert/sumo/sites";
    if (std::filesystem::is_directory(installed)) return installed;
  }
  return CLEARCERT_SUMO_SITES_SOURCE_DIR;
}

}  // namespace clearcert::sumo
