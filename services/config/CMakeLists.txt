# What the services' configuration readers and command lines share: YAML sections whose keys
# must all be known, and CLI11 parse errors that exit 2.
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)

add_library(clearcert_config src/yaml_section.cpp)
target_compile_options(clearcert_config PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(clearcert_config PUBLIC clearcert::core yaml-cpp CLI11::CLI11)
