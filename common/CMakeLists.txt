find_package(OpenSSL REQUIRED COMPONENTS Crypto)

add_library(clearcert_core
  src/conformal.cpp
  src/error.cpp
  src/evaluation.cpp
  src/exchangeability.cpp
  src/features.cpp
  src/fingerprint.cpp
  src/geometry.cpp
  src/held_out.cpp
  src/percentile.cpp
  src/risk.cpp
  src/selection.cpp
  src/session_rate.cpp
  src/trajectory.cpp
)
add_library(clearcert::core ALIAS clearcert_core)
set_target_properties(clearcert_core PROPERTIES EXPORT_NAME core OUTPUT_NAME clearcert_core
                                                POSITION_INDEPENDENT_CODE ON)
target_compile_features(clearcert_core PUBLIC cxx_std_20)
target_compile_options(clearcert_core PRIVATE ${CLEARCERT_WARNINGS} ${CLEARCERT_CORE_OPTIMIZATION})
target_include_directories(clearcert_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(clearcert_core PRIVATE OpenSSL::Crypto)

include(CMakePackageConfigHelpers)
install(TARGETS clearcert_core EXPORT clearcertTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/clearcert DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT clearcertTargets NAMESPACE clearcert::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/clearcert)
configure_package_config_file(cmake/clearcertConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/clearcertConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/clearcert)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/clearcertConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/clearcertConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/clearcertConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/clearcert)
