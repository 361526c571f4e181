cmake_minimum_required(VERSION 3.25)
project(peendem VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 library for impact-driven discrete element simulation")

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(PEENDEM_TOP_LEVEL ON)
else()
  set(PEENDEM_TOP_LEVEL OFF)
endif()

option(PEENDEM_BUILD_TESTS "Build peendem's tests" ${PEENDEM_TOP_LEVEL})
option(PEENDEM_BUILD_BENCHMARKS "Build peendem's Google Benchmark targets" ${PEENDEM_TOP_LEVEL})
option(PEENDEM_BUILD_EXAMPLES "Build peendem's example programs" ${PEENDEM_TOP_LEVEL})
option(PEENDEM_BUILD_FUZZERS "Build the libFuzzer targets (clang)" OFF)
option(PEENDEM_SANITIZE "This build runs under ASan+UBSan (tests scale down long runs)" OFF)
set(PEENDEM_MARCH "native" CACHE STRING
    "-march used for peendem's own tests, benchmarks and examples (empty: compiler default)")

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(cmake/peendemFindXsimd.cmake)

add_library(peendem INTERFACE)
add_library(peendem::peendem ALIAS peendem)
target_compile_features(peendem INTERFACE cxx_std_20)
target_include_directories(peendem INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(peendem INTERFACE Eigen3::Eigen xsimd)

include(CMakePackageConfigHelpers)
install(DIRECTORY include/peendem DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS peendem EXPORT peendemTargets)
# Header-only: the package is architecture independent (lives under share/).
set(PEENDEM_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/peendem)
install(EXPORT peendemTargets NAMESPACE peendem:: DESTINATION ${PEENDEM_CMAKE_DIR})
configure_package_config_file(cmake/peendemConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/peendemConfig.cmake INSTALL_DESTINATION ${PEENDEM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/peendemConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/peendemConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/peendemConfigVersion.cmake
              cmake/peendemFindXsimd.cmake
        DESTINATION ${PEENDEM_CMAKE_DIR})

# Flags for peendem's own programs (never forced on consumers of the INTERFACE target).
add_library(peendem_project_options INTERFACE)
target_compile_options(peendem_project_options INTERFACE -Wall -Wextra -Wpedantic)
if(PEENDEM_MARCH)
  target_compile_options(peendem_project_options INTERFACE -march=${PEENDEM_MARCH})
endif()
if(PEENDEM_SANITIZE)
  target_compile_definitions(peendem_project_options INTERFACE PEENDEM_SANITIZE=1)
endif()
# OpenMP lets a scene split its passes over SceneSettings::threads (core/threads.hpp). Never
# forced on consumers of the INTERFACE target: they link OpenMP::OpenMP_CXX themselves.
option(PEENDEM_OPENMP "Build peendem's own programs with OpenMP where the compiler has it" ON)
if(PEENDEM_OPENMP)
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(peendem_project_options INTERFACE OpenMP::OpenMP_CXX)
  endif()
endif()

option(PEENDEM_KERNEL_DISPATCH "Also build peendem's pair kernels for several x86 archs, dispatched at run time (tests, benchmarks)" OFF)
include(cmake/peendemDispatch.cmake)

if(PEENDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PEENDEM_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(PEENDEM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(PEENDEM_BUILD_EXAMPLES)
  add_subdirectory(examples)
  # `cmake --workflow --preset demo` builds and runs the main example: the shot-peening scene
  # when it is there, else the single-impact example.
  if(NOT TARGET demo AND TARGET single_impact)
    add_custom_target(demo COMMAND single_impact DEPENDS single_impact VERBATIM)
  endif()
endif()
