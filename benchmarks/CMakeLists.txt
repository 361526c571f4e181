# Each benchmark lives in benchmarks/<name>/ with its own CMakeLists.txt; a benchmark that
# should run in `cmake --workflow --preset bench` appends its command to the `bench` target with
# peendem_add_bench(<target> [args...]).
find_package(benchmark REQUIRED)
add_custom_target(bench)
function(peendem_add_bench target)
  add_custom_command(TARGET bench POST_BUILD COMMAND $<TARGET_FILE:${target}> ${ARGN}
                     WORKING_DIRECTORY ${CMAKE_BINARY_DIR} VERBATIM)
  add_dependencies(bench ${target})
endfunction()
file(GLOB PEENDEM_BENCH_DIRS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS PEENDEM_BENCH_DIRS)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
