#include "clearcert/sumo/world.hpp"

#include <openssl/evp.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>

#include "clearcert/error.hpp"
#include "clearcert/sumo/fcd.hpp"
#include "clearcert/sumo/process.hpp"
#include "clearcert/sumo/recording_writer.hpp"
#include "clearcert/sumo/site.hpp"
#include "clearcert/sumo/vehicle_types.hpp"

namespace clearcert::sumo {
namespace {

// A run that was killed (Ctrl-C, SIGKILL) leaves its staging directory ".OUT.tmp-PID" behind:
// the next run for the same OUT removes those whose process no longer exists.
void remove_abandoned_staging(const std::filesystem::path& out) {
  const std::string prefix = "." + out.filename().string() + ".tmp-";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(out.parent_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string digits = name.substr(prefix.size());
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(digits.c_str(), nullptr, 10);
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive, or not ours
    std::filesystem::remove_all(entry.path(), ec);
  }
}

// Bumped whenever the conversion changes what a recording holds: part of the inputs hash.
constexpr const char* kGenerator = "clearcert-simulate/v1";
constexpr double kStepSeconds = 0.1;

std::string read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string sha256_hex(const std::string& data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(data.data(), data.size(), digest, &length, EVP_sha256(), nullptr);
  std::ostringstream hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex << std::hex << std::setw(2) << std::setfill('0') << static_cast<int>(digest[i]);
  }
  return hex.str();
}

// SUMO's --seed is an int: a seed for (world seed, site, recording) in [0, 2^31).
int run_seed(std::uint64_t seed, const std::string& site, std::size_t recording) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : site) h = (h ^ c) * 0x100000001b3ULL;
  std::uint64_t z = seed * 0x9e3779b97f4a7c15ULL ^ h ^ (recording + 1) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return static_cast<int>((z ^ (z >> 31)) & 0x7fffffffULL);
}

std::string tail_of(const std::filesystem::path& log, std::size_t lines = 8) {
  std::ifstream in(log);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) {
    out += "\n  " + all[i];
  }
  return out;
}

// The log of a failed tool, copied out of the staging directory (which the failure removes)
// into the system's temporary directory, where the user can still read it whole.
std::filesystem::path keep_log(const std::filesystem::path& log, const std::string& what) {
  std::string name = "clearcert-simulate-" + std::to_string(::getpid()) + "-" + what + "-" +
                     log.filename().string();
  for (char& c : name) {
    if (c == ' ' || c == ',' || c == '/') c = '_';
  }
  std::error_code ec;
  const auto kept = std::filesystem::temp_directory_path(ec) / name;
  if (!ec) {
    std::filesystem::copy_file(log, kept, std::filesystem::copy_options::overwrite_existing, ec);
  }
  return ec ? std::filesystem::path() : kept;
}

void run_or_throw(const std::vector<std::string>& argv, const std::filesystem::path& log,
                  const std::string& what,
                  const std::function<void(std::string_view)>& on_output = {}) {
  const int status = run_program(argv, log, on_output);
  if (status != 0) {
    const auto kept = keep_log(log, what);
    throw std::runtime_error(what + ": " + argv[0] + " failed (exit status " +
                             std::to_string(status) + "), " +
                             (kept.empty() ? "its log" : kept.string()) + ":" + tail_of(log));
  }
}

// SUMO heads every file it writes with a comment holding the date and the absolute paths of
// its inputs; the network kept in the world drops it, so that the world's bytes depend only on
// its inputs.
std::string without_generated_comment(const std::string& xml) {
  const auto begin = xml.find("<!-- generated on");
  if (begin == std::string::npos) return xml;
  const auto end = xml.find("-->", begin);
  if (end == std::string::npos) return xml;
  auto after = end + 3;
  while (after < xml.size() && (xml[after] == '\n' || xml[after] == '\r')) ++after;
  return xml.substr(0, begin) + xml.substr(after);
}

struct Tools {
  std::string sumo, netconvert, duarouter, python, random_trips;
};

Tools find_tools(bool sumo_home_given) {
  auto need = [](const char* program, const char* package) {
    const auto p = find_program(program);
    if (!p) {
      throw std::runtime_error(std::string(program) + ": not found on PATH; install the Debian " +
                               "package '" + package + "' (deploy/install-deps.sh does)");
    }
    return p->string();
  };
  Tools t;
  t.sumo = need("sumo", "sumo");
  t.netconvert = need("netconvert", "sumo");
  t.duarouter = need("duarouter", "sumo");
  t.python = need("python3", "python3");
  const char* home = std::getenv("SUMO_HOME");
  t.random_trips = (std::filesystem::path(home) / "tools" / "randomTrips.py").string();
  if (!std::filesystem::is_regular_file(t.random_trips)) {
    // A SUMO_HOME of the user's that points elsewhere is the likelier cause than the package.
    if (sumo_home_given) {
      throw std::runtime_error(t.random_trips + ": not found under SUMO_HOME=" + home +
                               " (set in the environment); point it at SUMO's directory (the " +
                               "Debian package's is /usr/share/sumo) or unset it");
    }
    throw std::runtime_error(t.random_trips +
                             ": not found; install the Debian package "
                             "'sumo-tools' (deploy/install-deps.sh does)");
  }
  return t;
}

// The text between `prefix` and the next quote in `line` from `from` on, and where it ends.
std::optional<std::pair<std::string, std::size_t>> quoted_after(const std::string& line,
                                                                std::string_view prefix,
                                                                std::size_t from = 0) {
  const auto begin = line.find(prefix, from);
  if (begin == std::string::npos) return std::nullopt;
  const auto start = begin + prefix.size();
  const auto end = line.find('\'', start);
  if (end == std::string::npos) return std::nullopt;
  return std::pair{line.substr(start, end - start), end + 1};
}

std::string sumo_version(const Tools& tools, const std::filesystem::path& work) {
  const auto log = work / "sumo-version.log";
  run_or_throw({tools.sumo, "--version"}, log, "sumo --version");
  const std::string text = read_file(log);  // "Eclipse SUMO sumo Version 1.15.0\n ..."
  const auto at = text.find("Version ");
  const auto start = at == std::string::npos ? at : at + 8;
  const auto end = start == std::string::npos ? start : text.find_first_of(" \t\r\n", start);
  if (start == std::string::npos || end == start || start >= text.size()) {
    throw std::runtime_error("sumo --version: no version in its output");
  }
  return text.substr(start, end - start);
}

// Vehicles SUMO teleported (jam) or reported in a collision: their tracks jump or overlap.
//   Warning: Teleporting vehicle 'v'; waited too long (jam), lane='e_0', time=61.00.
//   Warning: Vehicle 'a'; collision with vehicle 'b', lane='e_0', gap=-1.00, time=3.10 ...
std::set<std::string> removed_vehicles(const std::filesystem::path& error_log) {
  std::set<std::string> out;
  std::ifstream in(error_log);
  for (std::string line; std::getline(in, line);) {
    if (const auto v = quoted_after(line, "Teleporting vehicle '")) out.insert(v->first);
    if (line.find("collision with vehicle '") == std::string::npos) continue;
    if (const auto a = quoted_after(line, "Vehicle '")) {
      out.insert(a->first);
      if (const auto b = quoted_after(line, "collision with vehicle '", a->second)) {
        out.insert(b->first);
      }
    }
  }
  return out;
}

struct Job {
  std::size_t site = 0;
  std::size_t index = 0;  // recording within the site
  double seconds = 0;     // recorded length
};

struct RecordingResult {
  std::size_t vehicles = 0, removed = 0, rows = 0;
};

// Removes a directory tree on scope exit unless released.
struct TreeGuard {
  std::filesystem::path path;
  ~TreeGuard() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

// Runs `work(i)` for i in [0, n) on `threads` threads; the first exception stops the rest and
// is rethrown.
void parallel_for(std::size_t n, std::size_t threads,
                  const std::function<void(std::size_t)>& work) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mutex;
  auto worker = [&] {
    for (std::size_t i; !failed && (i = next++) < n;) {
      try {
        work(i);
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  try {
    for (std::size_t t = 1; t < std::min(threads, n); ++t) pool.emplace_back(worker);
  } catch (const std::system_error& e) {
    // A joinable std::thread destroyed by the unwinding would terminate the process.
    failed = true;
    for (auto& t : pool) t.join();
    throw std::runtime_error(std::string("cannot start a SUMO worker thread: ") + e.what());
  }
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

void validate(const WorldOptions& o) {
  if (o.out.empty()) throw InvalidArgument("out", "must name a directory");
  if (!std::isfinite(o.minutes) || o.minutes <= 0) {
    throw InvalidArgument("minutes", "must be a positive number of minutes");
  }
  if (o.minutes > 24 * 60)
    throw InvalidArgument("minutes", "must be at most 1440 (a day) per site");
  // The loader takes frame ids up to 99 999 (≈ 2.8 h at 10 Hz); a recording stays below.
  if (!std::isfinite(o.recording_minutes) || o.recording_minutes < 0.5 ||
      o.recording_minutes > 120) {
    throw InvalidArgument("recording_minutes", "must be in [0.5, 120]");
  }
}

// --out, made absolute and normal: "world/", "." and "a/.." name a directory as well as "world"
// does, but normalize with an empty last component; the staging sibling and the rename need the
// directory's own name.
std::filesystem::path normal_out(const std::filesystem::path& given) {
  auto out = std::filesystem::absolute(given).lexically_normal();
  if (!out.has_filename() && out.has_relative_path()) out = out.parent_path();
  if (!out.has_relative_path()) {
    throw InvalidArgument("out", given.string() + " is the root directory: not a world");
  }
  return out;
}

// What must hold for a world to be written at `out` and renamed into place, checked before any
// SUMO run (a run of the default world takes ≈ 20 s, and finding out only at the end would
// waste it): the nearest existing ancestor is a directory this process may write in, and an
// existing `out` is a directory that may be moved aside (not a mount point, not immutable, not
// on a read-only file system).
void check_out(const std::filesystem::path& given, const std::filesystem::path& out) {
  std::error_code ec;
  const auto status = std::filesystem::status(out, ec);
  const bool exists = std::filesystem::exists(status);
  if (exists && !std::filesystem::is_directory(status)) {
    throw InvalidArgument("out", out.string() + " exists and is not a directory");
  }
  auto ancestor = out.parent_path();
  while (!std::filesystem::exists(ancestor, ec) && ancestor.has_relative_path()) {
    ancestor = ancestor.parent_path();
  }
  if (!std::filesystem::is_directory(ancestor, ec)) {
    throw InvalidArgument("out", "cannot create " + given.string() + ": " + ancestor.string() +
                                     " is not a directory");
  }
  if (::access(ancestor.c_str(), W_OK | X_OK) != 0) {
    throw InvalidArgument("out", "cannot create " + given.string() +
                                     ": no permission to write in " + ancestor.string() + " (" +
                                     std::strerror(errno) + ")");
  }
  if (!exists) return;
  struct stat self {
  }, parent{};
  if (::stat(out.c_str(), &self) == 0 && ::stat(out.parent_path().c_str(), &parent) == 0 &&
      self.st_dev != parent.st_dev) {
    throw InvalidArgument("out", out.string() +
                                     " is a mount point: a world is replaced by renaming "
                                     "it, which a mount point cannot be; give a directory "
                                     "inside it, e.g. " +
                                     (out / "world").string());
  }
  if (::access(out.c_str(), W_OK | X_OK) != 0) {
    throw InvalidArgument("out",
                          "cannot replace " + out.string() + " (" + std::strerror(errno) + ")");
  }
}

// The entries of an existing world directory that the world does not own: everything but
// world.json, the files its `files` lists and the directories holding them. A world.json
// without a usable list (from before it existed, or damaged) owns what `clearcert simulate`
// writes: maps/*.net.xml and <SITE>/vehicle_tracks_NNN.csv.gz. Sorted; directories are named
// once (their contents are not listed).
std::vector<std::string> foreign_entries(const std::filesystem::path& out,
                                         const nlohmann::json* manifest) {
  std::set<std::string> owned{"world.json"};
  const nlohmann::json* files = nullptr;
  if (manifest && manifest->is_object()) {
    const auto it = manifest->find("files");
    if (it != manifest->end() && it->is_object()) files = &*it;
  }
  if (files) {
    for (const auto& item : files->items()) {
      for (std::filesystem::path p = item.key(); !p.empty(); p = p.parent_path()) {
        owned.insert(p.generic_string());
      }
    }
  }
  auto owned_by_pattern = [](const std::filesystem::path& rel, bool directory) {
    const auto parts = std::distance(rel.begin(), rel.end());
    if (parts == 1) return directory;
    const std::string n = rel.filename().string();
    auto ends_with = [&](std::string_view suffix) {
      return n.size() >= suffix.size() &&
             n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (parts != 2 || directory) return false;
    if (rel.begin()->string() == "maps") return ends_with(".net.xml");
    return n.rfind("vehicle_tracks_", 0) == 0 && ends_with(".csv.gz");
  };
  std::vector<std::string> out_list;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(out, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    const auto rel = it->path().lexically_relative(out);
    const bool directory = it->is_directory(ec) && !it->is_symlink(ec);
    const bool mine = files ? owned.count(rel.generic_string()) > 0 &&
                                  (directory || it->is_regular_file(ec) || rel == "world.json")
                            : rel == "world.json" || owned_by_pattern(rel, directory);
    if (mine) continue;
    out_list.push_back(rel.generic_string() + (directory ? "/" : ""));
    if (directory) it.disable_recursion_pending();
  }
  std::sort(out_list.begin(), out_list.end());
  return out_list;
}

// Every file of a world but world.json, by path relative to it, with its size (`files`) and the
// SHA-256 of its bytes (`sha256`): what world.json lists so that a damaged world (a recording
// deleted, cut short or with bytes changed in place) is not reused.
struct FileList {
  nlohmann::json sizes = nlohmann::json::object();
  nlohmann::json sha256 = nlohmann::json::object();
};

FileList file_list(const std::filesystem::path& world) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(world)) {
    if (e.is_regular_file() && e.path().filename() != "world.json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  FileList out;
  for (const auto& f : files) {
    const auto name = f.lexically_relative(world).generic_string();
    out.sizes[name] = std::filesystem::file_size(f);
    out.sha256[name] = sha256_hex(read_file(f));
  }
  return out;
}

// Whether every file world.json lists is there with its size and its bytes' SHA-256 (the
// default world's ≈ 35 MB hash in ≈ 0.1 s). A world without the lists, from before they
// existed, cannot say, and is made again.
bool world_intact(const std::filesystem::path& world, const nlohmann::json& manifest) {
  const auto files = manifest.find("files");
  const auto hashes = manifest.find("sha256");
  if (files == manifest.end() || !files->is_object()) return false;
  if (hashes == manifest.end() || !hashes->is_object() || hashes->size() != files->size()) {
    return false;
  }
  for (const auto& [name, bytes] : files->items()) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(world / name, ec);
    if (ec || !bytes.is_number_unsigned() || size != bytes.get<std::uintmax_t>()) return false;
  }
  for (const auto& item : files->items()) {
    const auto expected = hashes->find(item.key());
    if (expected == hashes->end() || !expected->is_string() ||
        sha256_hex(read_file(world / item.key())) != expected->get<std::string>()) {
      return false;
    }
  }
  return true;
}

nlohmann::json summary_json(const WorldOptions& o, const WorldSummary& s, const FileList& files) {
  nlohmann::json sites = nlohmann::json::array();
  for (const auto& site : s.sites) {
    sites.push_back({{"name", site.name},
                     {"kind", site.kind},
                     {"recordings", site.recordings},
                     {"vehicles", site.vehicles},
                     {"removed_vehicles", site.removed},
                     {"rows", site.rows}});
  }
  return {{"source", "sumo"},
          {"generator", kGenerator},
          {"sumo_version", s.sumo_version},
          {"seed", o.seed},
          {"minutes_per_site", o.minutes},
          {"recording_minutes", o.recording_minutes},
          {"step_seconds", kStepSeconds},
          {"inputs_sha256", s.inputs_sha256},
          {"sites", sites},
          {"files", files.sizes},
          {"sha256", files.sha256}};
}

WorldSummary summary_from_json(const nlohmann::json& j) {
  WorldSummary s;
  s.sumo_version = j.at("sumo_version");
  s.inputs_sha256 = j.at("inputs_sha256");
  for (const auto& site : j.at("sites")) {
    s.sites.push_back({site.at("name"), site.at("kind"), site.at("recordings"), site.at("vehicles"),
                       site.at("removed_vehicles"), site.at("rows")});
  }
  return s;
}

}  // namespace

WorldSummary generate_world(const WorldOptions& options, const WorldProgress& progress) {
  validate(options);
  const auto out = normal_out(options.out);
  check_out(options.out, out);
  const auto manifest = out / "world.json";
  const bool out_exists = std::filesystem::exists(out);
  if (out_exists && !std::filesystem::is_empty(out) && !std::filesystem::exists(manifest)) {
    throw InvalidArgument("out",
                          out.string() + " exists and holds no world.json: not a world to replace");
  }

  const bool sumo_home_given = std::getenv("SUMO_HOME") != nullptr;
  setenv("SUMO_HOME", "/usr/share/sumo", /*overwrite=*/0);  // before any thread starts
  const Tools tools = find_tools(sumo_home_given);

  std::vector<Site> sites =
      load_sites(options.sites_root.empty() ? default_sites_root() : options.sites_root);
  if (!options.sites.empty()) {
    std::vector<Site> chosen;
    for (const auto& name : options.sites) {
      const auto it =
          std::find_if(sites.begin(), sites.end(), [&](const Site& s) { return s.name == name; });
      if (it == sites.end()) {
        std::string known;
        for (const auto& s : sites) known += (known.empty() ? "" : ", ") + s.name;
        throw InvalidArgument("sites", "unknown site '" + name + "' (known: " + known + ")");
      }
      if (std::none_of(chosen.begin(), chosen.end(),
                       [&](const Site& s) { return s.name == name; })) {
        chosen.push_back(*it);
      }
    }
    sites = chosen;
  }

  const auto staging =
      out.parent_path() / ("." + out.filename().string() + ".tmp-" + std::to_string(::getpid()));
  TreeGuard staging_guard;
  const auto work = staging / ".work";
  try {
    std::filesystem::create_directories(out.parent_path());
    remove_abandoned_staging(out);
    std::filesystem::remove_all(staging);
    staging_guard.path = staging;
    std::filesystem::create_directories(work);
    std::filesystem::create_directories(staging / "maps");
  } catch (const std::filesystem::filesystem_error& e) {
    throw InvalidArgument("out", "cannot create " + options.out.string() + " (" +
                                     e.path1().string() + ": " + e.code().message() + ")");
  }

  WorldSummary summary;
  summary.sumo_version = sumo_version(tools, work);
  {
    std::ostringstream key;
    key << kGenerator << "\nsumo " << summary.sumo_version << "\nseed " << options.seed
        << "\nminutes " << options.minutes << "\nrecording_minutes " << options.recording_minutes
        << "\n";
    for (const auto& site : sites) {
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::recursive_directory_iterator(site.directory)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      key << "site " << site.name << "\n";
      for (const auto& f : files) {
        key << f.lexically_relative(site.directory).string() << " " << sha256_hex(read_file(f))
            << "\n";
      }
    }
    summary.inputs_sha256 = sha256_hex(key.str());
  }
  if (std::filesystem::exists(manifest)) {
    std::optional<nlohmann::json> j;
    try {
      j = nlohmann::json::parse(read_file(manifest));
      if (!options.force && j->value("inputs_sha256", "") == summary.inputs_sha256 &&
          world_intact(out, *j)) {
        WorldSummary reused = summary_from_json(*j);
        reused.reused = true;
        return reused;
      }
    } catch (const nlohmann::json::exception&) {
      // Not a world this version wrote: regenerate it.
    }
    // The world is replaced as a whole: anything else in it (a user's notes, an analysis) would
    // go with it. Refused unless --force says so.
    if (!options.force) {
      const auto foreign = foreign_entries(out, j && j->is_object() ? &*j : nullptr);
      if (!foreign.empty()) {
        std::string listed = foreign.front();
        if (foreign.size() > 1) {
          listed += " and " + std::to_string(foreign.size() - 1) + " other entr" +
                    (foreign.size() > 2 ? "ies" : "y");
        }
        throw InvalidArgument(
            "out", out.string() + " holds " + listed +
                       ", not part of the world: regenerating the world replaces the directory "
                       "as a whole and would delete it; move it out, choose another --out, or "
                       "pass --force to replace the directory with everything in it");
      }
    }
  }

  const std::size_t threads =
      options.threads ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::map<std::string, Box>> types(sites.size());
  std::vector<std::filesystem::path> nets(sites.size());
  for (std::size_t s = 0; s < sites.size(); ++s) {
    types[s] = load_vehicle_types(sites[s].additional);
    nets[s] = work / (sites[s].name + ".net.xml");
  }

  std::vector<Job> jobs;
  const double recorded = options.minutes * 60.0;
  const double longest = options.recording_minutes * 60.0;
  for (std::size_t s = 0; s < sites.size(); ++s) {
    double left = recorded;
    for (std::size_t r = 0; left > 1e-9; ++r) {
      jobs.push_back({s, r, std::min(left, longest)});
      left -= longest;
    }
  }
  std::mutex progress_mutex;
  std::size_t done = 0;
  const std::size_t total = sites.size() + jobs.size();
  auto step_done = [&] {
    std::lock_guard lock(progress_mutex);
    ++done;
    if (progress) progress(done, total);
  };
  if (progress) progress(0, total);

  parallel_for(sites.size(), threads, [&](std::size_t s) {
    const auto dir = work / sites[s].name;
    std::filesystem::create_directories(dir);
    run_or_throw(
        {tools.netconvert, "-c", sites[s].netconvert_config.string(), "-o", nets[s].string(),
         "--seed", std::to_string(run_seed(options.seed, sites[s].name, 0))},
        dir / "netconvert.log", "site " + sites[s].name);
    const std::string net = read_file(nets[s]);
    std::ofstream(staging / "maps" / (sites[s].name + ".net.xml"), std::ios::binary)
        << without_generated_comment(net);
    std::filesystem::create_directories(staging / sites[s].name);
    step_done();
  });

  std::vector<RecordingResult> results(jobs.size());
  parallel_for(jobs.size(), threads, [&](std::size_t j) {
    const Job& job = jobs[j];
    const Site& site = sites[job.site];
    char name[64];
    std::snprintf(name, sizeof name, "vehicle_tracks_%03zu", job.index);
    const auto dir = work / site.name / name;
    std::filesystem::create_directories(dir);
    const std::string what = "site " + site.name + ", recording " + name;
    const std::string seed = std::to_string(run_seed(options.seed, site.name, job.index));
    const auto warmup_frames =
        static_cast<std::int64_t>(std::llround(site.warmup_seconds / kStepSeconds));
    const auto frames = static_cast<std::int64_t>(std::llround(job.seconds / kStepSeconds));
    std::ostringstream end_time;  // exclusive: SUMO does not run the step at --end
    end_time << (warmup_frames + frames + 1) * kStepSeconds;
    const auto trips = dir / "trips.xml", routes = dir / "routes.xml", log = dir / "tools.log";

    std::vector<std::string> random_trips{tools.python, tools.random_trips,
                                          "-n",         nets[job.site].string(),
                                          "-o",         trips.string(),
                                          "--seed",     seed,
                                          "--begin",    "0",
                                          "--end",      end_time.str()};
    random_trips.insert(random_trips.end(), site.random_trips_args.begin(),
                        site.random_trips_args.end());
    run_or_throw(random_trips, log, what);
    run_or_throw({tools.duarouter, "-n", nets[job.site].string(), "--route-files", trips.string(),
                  "--additional-files", site.additional.string(), "-o", routes.string(),
                  "--vtype-output", (dir / "vtypes.out.xml").string(), "--seed", seed,
                  "--ignore-errors", "--no-step-log", "--no-warnings"},
                 log, what);

    RecordingWriter writer(kStepSeconds);
    std::string id, type;
    bool own_error = false;  // the callback's own error names the site and recording already
    FcdParser parser([&](const FcdSample& s) {
      const std::int64_t frame = std::llround(s.time / kStepSeconds) - warmup_frames;
      if (frame < 1 || frame > frames) return;
      type.assign(s.type);
      const auto box = types[job.site].find(type);
      if (box == types[job.site].end()) {
        own_error = true;
        throw std::runtime_error(what + ": vehicle type '" + type + "' has no vType in " +
                                 site.additional.string());
      }
      id.assign(s.id);
      writer.add(id, type, box->second, frame,
                 box_centre_pose(s.x, s.y, s.angle_degrees, box->second.length), s.speed);
    });
    std::ostringstream fcd_begin;
    fcd_begin << (warmup_frames + 1) * kStepSeconds;
    const auto errors = dir / "sumo-errors.log";
    std::vector<std::string> sumo{tools.sumo,
                                  "-n",
                                  nets[job.site].string(),
                                  "-r",
                                  routes.string(),
                                  "--additional-files",
                                  site.additional.string(),
                                  "--step-length",
                                  "0.1",
                                  "--seed",
                                  seed,
                                  "--begin",
                                  "0",
                                  "--end",
                                  end_time.str(),
                                  "--fcd-output",
                                  "/dev/fd/3",
                                  "--fcd-output.attributes",
                                  "x,y,angle,speed,type",
                                  "--device.fcd.begin",
                                  fcd_begin.str(),
                                  "--no-step-log",
                                  "--duration-log.disable",
                                  "--error-log",
                                  errors.string()};
    sumo.insert(sumo.end(), site.sumo_args.begin(), site.sumo_args.end());
    // FCD that cannot be read (none at all from a sumo that exited 0, a malformed attribute) is
    // SUMO's failure, not a usage error: named by the site, the recording and sumo's log.
    auto feed = [&](std::string_view chunk, bool last) {
      try {
        parser.feed(chunk, last);
      } catch (const std::exception& e) {
        if (own_error) throw;
        const auto kept = keep_log(dir / "sumo.log", what);
        throw std::runtime_error(what + ": sumo's FCD output is unreadable (" + e.what() + "), " +
                                 (kept.empty() ? "its log" : kept.string()) + ":" +
                                 tail_of(dir / "sumo.log"));
      }
    };
    run_or_throw(sumo, dir / "sumo.log", what,
                 [&](std::string_view chunk) { feed(chunk, /*last=*/false); });
    feed({}, /*last=*/true);

    const std::set<std::string> removed = removed_vehicles(errors);
    RecordingResult& r = results[j];
    r.rows = writer.write(staging / site.name / (std::string(name) + ".csv.gz"), removed);
    r.vehicles = writer.vehicles();
    for (const auto& v : removed) r.removed += writer.has(v);
    r.vehicles -= r.removed;
    step_done();
  });

  for (std::size_t s = 0; s < sites.size(); ++s) {
    SiteSummary site{sites[s].name, sites[s].kind};
    for (std::size_t j = 0; j < jobs.size(); ++j) {
      if (jobs[j].site != s) continue;
      ++site.recordings;
      site.vehicles += results[j].vehicles;
      site.removed += results[j].removed;
      site.rows += results[j].rows;
    }
    summary.sites.push_back(site);
  }
  std::filesystem::remove_all(work);
  std::ofstream(staging / "world.json")
      << summary_json(options, summary, file_list(staging)).dump(2) << "\n";

  // Into place: the old world (if any) is moved aside first and removed only once the new one
  // stands where it stood.
  TreeGuard old_guard;
  const auto old =
      out.parent_path() / ("." + out.filename().string() + ".old-" + std::to_string(::getpid()));
  std::error_code ec;
  if (out_exists) {
    std::filesystem::rename(out, old, ec);
    if (ec) {
      throw std::runtime_error("--out: cannot move the old world " + out.string() +
                               " aside to replace it (" + ec.message() + "); it is left as it was");
    }
    old_guard.path = old;
  }
  std::filesystem::rename(staging, out, ec);
  if (ec) {
    // Another `clearcert simulate` for the same --out finished first (or a directory was made
    // there meanwhile): its world stays; ours, and the old world, are not put in its place.
    if (out_exists && !std::filesystem::exists(out)) {
      std::error_code back;
      std::filesystem::rename(old, out, back);
      if (!back) old_guard.path.clear();
    }
    throw std::runtime_error(
        "--out: cannot put the new world in place at " + out.string() + " (" + ec.message() + ")" +
        (std::filesystem::exists(out) ? ": something else wrote it meanwhile (another clearcert "
                                        "simulate for the same --out?); it is left as it is"
                                      : std::string()));
  }
  staging_guard.path.clear();
  return summary;
}

}  // namespace clearcert::sumo
