# libFuzzer targets (clang only): cmake --workflow --preset fuzz builds them and runs each for
# PEENDEM_FUZZ_SECONDS on a copy of its seed corpus (tests/fuzz/corpus/<name>/). A crash, leak
# or sanitizer report fails the build step.
set(PEENDEM_FUZZ_SECONDS 60 CACHE STRING "seconds each fuzzer runs in the `fuzz` target")
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PEENDEM_BUILD_FUZZERS needs clang (libFuzzer); configure with the fuzz preset")
endif()
add_custom_target(fuzz)
file(GLOB PEENDEM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source IN LISTS PEENDEM_FUZZ_SOURCES)
  get_filename_component(stem ${source} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${stem})
  add_executable(${stem} ${source})
  target_compile_options(${stem} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -g)
  target_link_options(${stem} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${stem} PRIVATE peendem::peendem peendem_project_options)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  add_custom_target(run_${stem}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${work}
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${work}
    COMMAND $<TARGET_FILE:${stem}> -max_total_time=${PEENDEM_FUZZ_SECONDS} -timeout=10
            -rss_limit_mb=2048 -print_final_stats=1 ${work}
    DEPENDS ${stem} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} VERBATIM)
  add_dependencies(fuzz run_${stem})
endforeach()
