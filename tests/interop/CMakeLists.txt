# Interoperability with a second DDS implementation: Cyclone DDS 0.10 (Debian cyclonedds-dev,
# idlc from cyclonedds-tools) talks to the real clearcert-evaluator (Fast DDS 2.9).
# The test process links Cyclone only; the evaluator runs in its own process, so the two DDS
# stacks never share an address space.
enable_language(C)
find_package(CycloneDDS CONFIG REQUIRED)

# Cyclone's C types generated from OUR idl files, as they are (no annotations added, no
# default-extensibility override), in a static library of their own.
set(interop_idl_dir ${PROJECT_SOURCE_DIR}/idl)
idlc_generate(TARGET clearcert_idl_cyclone_gen
  BASE_DIR ${interop_idl_dir}
  INCLUDES ${interop_idl_dir}/clearcert/v2
  FILES
    ${interop_idl_dir}/clearcert/v2/types.idl
    ${interop_idl_dir}/clearcert/v2/query.idl
    ${interop_idl_dir}/clearcert/v2/certificate.idl)
add_library(clearcert_idl_cyclone STATIC)
target_link_libraries(clearcert_idl_cyclone PRIVATE clearcert_idl_cyclone_gen)
target_link_libraries(clearcert_idl_cyclone PUBLIC CycloneDDS::ddsc)
target_include_directories(clearcert_idl_cyclone PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
# Generated code: not ours to warn about (as for fastddsgen's output in idl/).
target_compile_options(clearcert_idl_cyclone PRIVATE -w)

clearcert_add_test(NAME interop_cyclone_test
  SOURCES cyclone_interop_test.cpp
  LIBS clearcert_idl_cyclone)
target_compile_definitions(interop_cyclone_test PRIVATE
  CLEARCERT_EVALUATOR_BIN="$<TARGET_FILE:clearcert-evaluator>")
add_dependencies(interop_cyclone_test clearcert-evaluator)
