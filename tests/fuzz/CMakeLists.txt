# libFuzzer targets (clang only): cmake --workflow --preset fuzz builds them and runs each for
# PEENDEM_FUZZ_SECONDS on a copy of its seed corpus (tests/fuzz/corpus/<name>/), with the
# dictionary tests/fuzz/<name>.dict when there is one. A crash, leak or sanitizer report fails
# the build step.
#   fuzz_stl         geometry/stl.hpp: read_stl_from_memory
#   fuzz_scene_toml  examples/common/scene_options.hpp: the shot_peening scene file (TOML)
set(PEENDEM_FUZZ_SECONDS 60 CACHE STRING "seconds each fuzzer runs in the `fuzz` target")
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PEENDEM_BUILD_FUZZERS needs clang (libFuzzer); configure with the fuzz preset")
endif()
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
# Debian's tomlplusplus target links its shared library, built without instrumentation, so the
# fuzzer would see no coverage inside the parser: use its headers only (TOML_HEADER_ONLY=1),
# compiled here with the fuzzer's instrumentation and sanitizers.
get_target_property(PEENDEM_TOML_INCLUDE tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)

add_custom_target(fuzz)
file(GLOB PEENDEM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source IN LISTS PEENDEM_FUZZ_SOURCES)
  get_filename_component(stem ${source} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${stem})
  add_executable(${stem} ${source})
  target_compile_options(${stem} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -g)
  target_link_options(${stem} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${stem} PRIVATE peendem::peendem peendem_project_options)
  if(name STREQUAL "scene_toml")
    target_include_directories(${stem} PRIVATE ${PROJECT_SOURCE_DIR}/examples/common
                                               ${PEENDEM_TOML_INCLUDE})
    target_compile_definitions(${stem} PRIVATE TOML_HEADER_ONLY=1)
    target_link_libraries(${stem} PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)
  endif()
  set(dict "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.dict)
    set(dict -dict=${CMAKE_CURRENT_SOURCE_DIR}/${name}.dict)
  endif()
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  add_custom_target(run_${stem}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${work}
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${work}
    COMMAND $<TARGET_FILE:${stem}> -max_total_time=${PEENDEM_FUZZ_SECONDS} -timeout=10
            -rss_limit_mb=2048 -print_final_stats=1 ${dict} ${work}
    DEPENDS ${stem} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} VERBATIM)
  add_dependencies(fuzz run_${stem})
endforeach()
