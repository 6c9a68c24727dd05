# clearcert_replay: the offline study on recorded INTERACTION traffic (issue 3).
find_package(ZLIB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tinyxml2 REQUIRED)

add_library(clearcert_replay
  src/clearance_stats.cpp
  src/closed_loop.cpp
  src/closed_loop_report.cpp
  src/closed_loop_svg.cpp
  src/config.cpp
  src/data_source.cpp
  src/lane_map.cpp
  src/lane_route.cpp
  src/lanelet2_reader.cpp
  src/map_lookup.cpp
  src/map_pipeline.cpp
  src/mission_route.cpp
  src/native.cpp
  src/predictor.cpp
  src/progress.cpp
  src/proposals.cpp
  src/report.cpp
  src/report_common.cpp
  src/route.cpp
  src/scenario.cpp
  src/sessions.cpp
  src/study.cpp
  src/sumo_net_reader.cpp
  src/svg.cpp
  src/tracks.cpp
  src/transverse_mercator.cpp
  src/vehicle_model.cpp
)
add_library(clearcert::replay ALIAS clearcert_replay)
target_compile_options(clearcert_replay PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Eigen is public: mission_route.hpp works in Eigen vectors.
target_link_libraries(clearcert_replay PUBLIC clearcert::core Eigen3::Eigen
  PRIVATE ZLIB::ZLIB nlohmann_json::nlohmann_json Threads::Threads tinyxml2::tinyxml2)
