# What the services' configuration readers share: YAML sections whose keys must all be known.
find_package(yaml-cpp REQUIRED)

add_library(clearcert_config src/yaml_section.cpp)
target_compile_options(clearcert_config PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(clearcert_config PUBLIC clearcert::core yaml-cpp)
