# clearcert_sumo: the built-in traffic world. SUMO's programs (netconvert, randomTrips.py,
# duarouter, sumo) run on the plain inputs in sites/, and their FCD becomes recordings in the
# INTERACTION track format (docs/simulate.md).
find_package(EXPAT REQUIRED)
find_package(ZLIB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)

add_library(clearcert_sumo
  src/fcd.cpp
  src/process.cpp
  src/recording_writer.cpp
  src/site.cpp
  src/vehicle_types.cpp
  src/world.cpp
)
target_compile_options(clearcert_sumo PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_sumo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(clearcert_sumo PRIVATE
  CLEARCERT_SUMO_SITES_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/sites")
target_link_libraries(clearcert_sumo PUBLIC clearcert::core
  PRIVATE EXPAT::EXPAT ZLIB::ZLIB yaml-cpp nlohmann_json::nlohmann_json Eigen3::Eigen
          OpenSSL::Crypto Threads::Threads)

install(DIRECTORY sites DESTINATION ${CMAKE_INSTALL_DATADIR}/clearcert/sumo)
