find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Boost.Math (Debian libboost-dev, header-only): the Student t quantile; without it the
# program is left out.
find_package(Boost 1.71 QUIET)
if(NOT Boost_FOUND)
  message(STATUS "peen_study: not built (needs the Boost headers: libboost-dev)")
  return()
endif()

# MPI is optional: with it the study's runs spread over `mpirun -np N` ranks; without, the same
# program runs them serially (examples/common/mpi_batch.hpp).
option(PEENDEM_EXAMPLES_WITH_MPI "Build peen_study and peen_optimise with MPI when found" ON)
if(PEENDEM_EXAMPLES_WITH_MPI)
  find_package(MPI COMPONENTS CXX)
endif()

add_executable(peen_study main.cpp)
target_include_directories(peen_study PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
target_link_libraries(peen_study PRIVATE peendem::peendem peendem_project_options CLI11::CLI11
                                         tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
                                         Boost::headers)
if(MPI_CXX_FOUND)
  target_link_libraries(peen_study PRIVATE MPI::MPI_CXX)
  target_compile_definitions(peen_study PRIVATE PEENDEM_EXAMPLES_MPI=1)
endif()

if(PEENDEM_BUILD_TESTS)
  add_executable(peen_study_check check_study.cpp)
  target_link_libraries(peen_study_check PRIVATE peendem_project_options nlohmann_json::nlohmann_json)
  target_compile_features(peen_study_check PRIVATE cxx_std_20)
  set(tiny ${CMAKE_CURRENT_SOURCE_DIR}/tests/tiny.toml)
  # 2 angles x 2 seeds x 200 shots: rows against shot_peening --json, means and CIs recomputed.
  add_test(NAME examples.peen_study_tiny
           COMMAND ${CMAKE_COMMAND} -DSTUDY=$<TARGET_FILE:peen_study> -DCHECK=$<TARGET_FILE:peen_study_check>
                   -DSHOT_PEENING=$<TARGET_FILE:shot_peening> -DTOML=${tiny}
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/tiny -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/tiny_test.cmake)
  set_tests_properties(examples.peen_study_tiny PROPERTIES TIMEOUT 300)
  # 2 shot diameters x 2 seeds x 200 shots without shot-shot contacts: as the tiny study, and
  # per row mass per shot = rho pi d^3 / 6, one impact per shot, energy m v^2 (1 - e^2) / 2.
  add_test(NAME examples.peen_study_shot_diameter
           COMMAND ${CMAKE_COMMAND} -DSTUDY=$<TARGET_FILE:peen_study> -DCHECK=$<TARGET_FILE:peen_study_check>
                   -DSHOT_PEENING=$<TARGET_FILE:shot_peening> -DTOML=${CMAKE_CURRENT_SOURCE_DIR}/tests/shot_diameter.toml
                   -DCHECK_FLAG=--shot-size -DOUT=${CMAKE_CURRENT_BINARY_DIR}/shot_diameter
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/tiny_test.cmake)
  set_tests_properties(examples.peen_study_shot_diameter PROPERTIES TIMEOUT 300)
  # 2 step counts of the resolved contacts x 2 seeds: each row against shot_peening
  # --resolved-steps N (the step count changes the figures, so a lost key fails the check).
  add_test(NAME examples.peen_study_resolved_steps
           COMMAND ${CMAKE_COMMAND} -DSTUDY=$<TARGET_FILE:peen_study> -DCHECK=$<TARGET_FILE:peen_study_check>
                   -DSHOT_PEENING=$<TARGET_FILE:shot_peening> -DTOML=${CMAKE_CURRENT_SOURCE_DIR}/tests/resolved_steps.toml
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/resolved_steps -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/tiny_test.cmake)
  set_tests_properties(examples.peen_study_resolved_steps PROPERTIES TIMEOUT 300)
  foreach(case IN ITEMS unknown_key wrong_type bad_value unknown_sweep shot_diameter_negative shot_diameter_bore
                        non_ascii)
    add_test(NAME examples.peen_study_${case}
             COMMAND peen_study ${CMAKE_CURRENT_SOURCE_DIR}/tests/${case}.toml --out ${CMAKE_CURRENT_BINARY_DIR}/${case})
  endforeach()
  set_tests_properties(examples.peen_study_unknown_key PROPERTIES PASS_REGULAR_EXPRESSION "unknown key 'study.bogus'")
  set_tests_properties(examples.peen_study_wrong_type PROPERTIES PASS_REGULAR_EXPRESSION "sweep.angle: expected a number, got string")
  set_tests_properties(examples.peen_study_bad_value PROPERTIES PASS_REGULAR_EXPRESSION "angle = 120 is outside the allowed range")
  set_tests_properties(examples.peen_study_unknown_sweep PROPERTIES PASS_REGULAR_EXPRESSION "unknown key 'sweep.shot_hardness'")
  set_tests_properties(examples.peen_study_shot_diameter_negative PROPERTIES
    PASS_REGULAR_EXPRESSION "shot_diameter = -0.0001 is outside the allowed range \\(5e-05, 0.005\\]")
  set_tests_properties(examples.peen_study_shot_diameter_bore PROPERTIES
    PASS_REGULAR_EXPRESSION "shot_diameter = 0.003 is outside the allowed range \\(5e-05, 0.003\\): below nozzle_diameter = 0.003")
  set_tests_properties(examples.peen_study_non_ascii PROPERTIES
    PASS_REGULAR_EXPRESSION "non_ascii.toml:3: non-ASCII character outside a string or comment")
  # A directory for the study file is refused (toml++ alone read it as an empty study).
  add_test(NAME examples.peen_study_directory
           COMMAND peen_study ${CMAKE_CURRENT_SOURCE_DIR}/tests --out ${CMAKE_CURRENT_BINARY_DIR}/directory)
  set_tests_properties(examples.peen_study_directory PROPERTIES
    PASS_REGULAR_EXPRESSION "tests: cannot be read \\(is a directory, not a file\\)")
  if(MPI_CXX_FOUND)
    # The same tiny study on 2 ranks: runs.csv and summary.csv byte for byte the serial ones.
    add_test(NAME examples.peen_study_mpi
             COMMAND ${CMAKE_COMMAND} -DSTUDY=$<TARGET_FILE:peen_study> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                     -DTOML=${tiny} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/tiny_mpi
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/mpi_test.cmake)
    set_tests_properties(examples.peen_study_mpi PROPERTIES TIMEOUT 300)
  endif()
endif()
