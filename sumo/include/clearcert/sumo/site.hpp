// A SUMO site: the plain SUMO inputs of one kind of road (a network description, vehicle
// types, demand settings) and the manifest `site.yaml` that names them.
//
//   kind: signalised four-way intersection   # free text for reports
//   netconvert: site.netccfg                 # netconvert configuration, relative to site.yaml
//   additional: vtypes.add.xml               # vehicle types (a vTypeDistribution "mix")
//   warmup_seconds: 60                       # simulated time discarded before recording
//   random_trips: [--period=1.1, ...]        # extra randomTrips.py arguments
//   sumo_args: [--time-to-teleport=120]      # extra sumo arguments (optional)
//
// A site's name is its directory's name. Malformed manifests throw InvalidArgument naming the
// file and the key.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace clearcert::sumo {

struct Site {
  std::string name;  // directory name, e.g. "SUMO_Roundabout"
  std::string kind;
  std::filesystem::path directory;
  std::filesystem::path netconvert_config;
  std::filesystem::path additional;
  double warmup_seconds = 60.0;
  std::vector<std::string> random_trips_args;
  std::vector<std::string> sumo_args;
};

// Reads `directory/site.yaml`.
Site load_site(const std::filesystem::path& directory);

// Every site under `sites_root` (each subdirectory holding a site.yaml), sorted by name.
std::vector<Site> load_sites(const std::filesystem::path& sites_root);

// The sites shipped with clearcert: $CLEARCERT_SUMO_SITES, else the installed
// share/clearcert/sumo/sites beside the running executable, else the source tree's sumo/sites.
std::filesystem::path default_sites_root();

}  // namespace clearcert::sumo
