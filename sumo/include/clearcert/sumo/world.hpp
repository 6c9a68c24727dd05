// `clearcert simulate`: a traffic world made with SUMO, written as recordings the replay reads.
//
//   OUT/<SITE>/vehicle_tracks_NNN.csv.gz   one recording per simulation run (10 Hz)
//   OUT/maps/<SITE>.net.xml                the site's SUMO network
//   OUT/world.json                         source "sumo", SUMO's version, seed, inputs, counts
//
// Per site: netconvert builds the network from the site's plain inputs; per recording,
// randomTrips.py and duarouter make the demand and sumo runs at 0.1 s steps, its FCD streamed
// through a pipe (never stored whole). A vehicle SUMO teleports (a jam or a collision) is
// removed from the recording and counted. Seeds derive from --seed, the site and the
// recording index; nothing reads the clock, so the same seed and inputs give the same bytes.
// Everything is written under a temporary sibling of OUT and renamed into place at the end: a
// failed run leaves OUT as it was.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace clearcert::sumo {

struct WorldOptions {
  std::filesystem::path out;
  std::filesystem::path sites_root;  // empty: default_sites_root()
  std::vector<std::string> sites;    // empty: every site
  std::uint64_t seed = 1;
  double minutes = 55.0;            // recorded minutes per site (default world: 330 sessions)
  double recording_minutes = 10.0;  // the longest recording; a site gets ⌈minutes / this⌉
  std::size_t threads = 2;          // simulations in parallel (0 = all cores)
  bool force = false;               // regenerate even when OUT holds this very world
};

struct SiteSummary {
  std::string name;
  std::string kind;
  std::size_t recordings = 0;
  std::size_t vehicles = 0;  // kept in the recordings
  std::size_t removed = 0;   // teleported or collided in SUMO, removed from the recordings
  std::size_t rows = 0;
};

struct WorldSummary {
  std::string sumo_version;
  std::string inputs_sha256;  // of the site inputs, the options and SUMO's version
  bool reused = false;        // OUT already held this world
  std::vector<SiteSummary> sites;
};

// Progress: recordings done of total.
using WorldProgress = std::function<void(std::size_t done, std::size_t total)>;

// Throws InvalidArgument for bad options, std::runtime_error naming the program (and the Debian
// package) when a SUMO tool is missing or fails.
WorldSummary generate_world(const WorldOptions& options, const WorldProgress& progress = {});

}  // namespace clearcert::sumo
