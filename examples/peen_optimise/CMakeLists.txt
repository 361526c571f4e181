find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Boost.Math (Debian libboost-dev, header-only: the Student t quantile) and NLopt (Debian
# libnlopt-cxx-dev: NLopt::nlopt with the C++ API); without them the program is left out.
find_package(Boost 1.71 QUIET)
find_package(NLopt QUIET)
if(NOT Boost_FOUND OR NOT NLopt_FOUND)
  message(STATUS "peen_optimise: not built (needs Boost headers and NLopt: libboost-dev libnlopt-cxx-dev)")
  return()
endif()

# MPI is optional (examples/common/mpi_batch.hpp); the same switch as peen_study's.
option(PEENDEM_EXAMPLES_WITH_MPI "Build peen_study and peen_optimise with MPI when found" ON)
if(PEENDEM_EXAMPLES_WITH_MPI)
  find_package(MPI COMPONENTS CXX)
endif()

add_executable(peen_optimise main.cpp)
target_include_directories(peen_optimise PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
target_link_libraries(peen_optimise PRIVATE peendem::peendem peendem_project_options CLI11::CLI11
                                            tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
                                            Boost::headers NLopt::nlopt)
if(MPI_CXX_FOUND)
  target_link_libraries(peen_optimise PRIVATE MPI::MPI_CXX)
  target_compile_definitions(peen_optimise PRIVATE PEENDEM_EXAMPLES_MPI=1)
endif()

if(PEENDEM_BUILD_TESTS)
  add_executable(peen_optimise_check check_optimise.cpp)
  target_link_libraries(peen_optimise_check PRIVATE peendem_project_options)
  target_compile_features(peen_optimise_check PRIVATE cxx_std_20)
  # Without shot-shot contacts every shot hits at v_i, so mean v_n = v_i sin(angle) exactly:
  # BOBYQA must go from 40 deg to the bound 90 deg; COBYLA, with v_n <= 80 m/s, to
  # asin(0.8) = 53.13 deg. Both: every evaluation inside [30, 90], best better than the start.
  foreach(case IN ITEMS bobyqa cobyla shot_diameter)
    add_test(NAME examples.peen_optimise_${case}
             COMMAND ${CMAKE_COMMAND} -DOPTIMISE=$<TARGET_FILE:peen_optimise>
                     -DCHECK=$<TARGET_FILE:peen_optimise_check> -DTOML=${CMAKE_CURRENT_SOURCE_DIR}/tests/${case}.toml
                     -DOUT=${CMAKE_CURRENT_BINARY_DIR}/${case} -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/optimise_test.cmake)
    set_tests_properties(examples.peen_optimise_${case} PROPERTIES TIMEOUT 300)
  endforeach()
  # ALGORITHM: the script fails unless the output names it (a PASS_REGULAR_EXPRESSION here
  # would make CTest ignore the script's exit code, so a failed check would pass).
  set_tests_properties(examples.peen_optimise_bobyqa PROPERTIES ENVIRONMENT "EXPECT=90;TOLERANCE=1.0;ALGORITHM=BOBYQA")
  set_tests_properties(examples.peen_optimise_cobyla PROPERTIES
                       ENVIRONMENT "EXPECT=53.13010235415598;TOLERANCE=0.5;ALGORITHM=COBYLA")
  # Energy lost ~ d^3 without shot-shot contacts: BOBYQA from 0.4 mm to the bound 1 mm.
  set_tests_properties(examples.peen_optimise_shot_diameter PROPERTIES
                       ENVIRONMENT "PARAMETER=shot_diameter;LOWER=0.3e-3;UPPER=1.0e-3;EXPECT=1.0e-3;TOLERANCE=0.01e-3;ALGORITHM=BOBYQA")
  add_test(NAME examples.peen_optimise_unknown_figure
           COMMAND peen_optimise ${CMAKE_CURRENT_SOURCE_DIR}/tests/unknown_figure.toml --out ${CMAKE_CURRENT_BINARY_DIR}/unknown)
  set_tests_properties(examples.peen_optimise_unknown_figure PROPERTIES
    PASS_REGULAR_EXPRESSION "optimise: no figure 'normal_velocity'")
  add_test(NAME examples.peen_optimise_unknown_key
           COMMAND peen_optimise ${CMAKE_CURRENT_SOURCE_DIR}/tests/unknown_key.toml --out ${CMAKE_CURRENT_BINARY_DIR}/unknown)
  set_tests_properties(examples.peen_optimise_unknown_key PROPERTIES
    PASS_REGULAR_EXPRESSION "unknown key 'optimise.bounds.shot_hardness'")
endif()
