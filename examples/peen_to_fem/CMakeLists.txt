find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(peen_to_fem main.cpp)
# examples/common: the scene options shared with shot_peening, the gnuplot helper.
target_include_directories(peen_to_fem PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
target_link_libraries(peen_to_fem PRIVATE peendem::peendem peendem_project_options CLI11::CLI11
                                          tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

# Smoke test of the command-line contract (only when peendem's tests are on): 6 shots through a
# 1.5 mm nozzle (so the dents land on the profile area) onto a coarse 2 mm block (about 20 s);
# checks the files, the CSV header and, with ccx (not under sanitizers: the FE run is the slow
# part and not peendem code), compressive S11 in the top layer.
if(PEENDEM_BUILD_TESTS)
  set(peen_to_fem_smoke_dir ${CMAKE_CURRENT_BINARY_DIR}/smoke)
  set(peen_to_fem_smoke_args --shots 6 --nozzle-diameter 0.0015 --block-size 2e-3 --block-depth 1.5e-3
      --elements-xy 10 --elements-z 5 --out ${peen_to_fem_smoke_dir})
  if(PEENDEM_SANITIZE)
    list(APPEND peen_to_fem_smoke_args --no-ccx)
  endif()
  string(REPLACE ";" "|" peen_to_fem_smoke_args "${peen_to_fem_smoke_args}")
  add_test(NAME examples.peen_to_fem_smoke
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:peen_to_fem>
                   "-DARGS=${peen_to_fem_smoke_args}" -DOUT=${peen_to_fem_smoke_dir}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/smoke_test.cmake)
  set_tests_properties(examples.peen_to_fem_smoke PROPERTIES TIMEOUT 120)
  add_test(NAME examples.peen_to_fem_no_out COMMAND peen_to_fem --shots 5 --no-ccx)
  set_tests_properties(examples.peen_to_fem_no_out PROPERTIES
    PASS_REGULAR_EXPRESSION "out: an output directory is required")
  add_test(NAME examples.peen_to_fem_bad_mesh
           COMMAND peen_to_fem --shots 5 --no-ccx --elements-z 0 --out ${CMAKE_CURRENT_BINARY_DIR}/bad)
  set_tests_properties(examples.peen_to_fem_bad_mesh PROPERTIES
    PASS_REGULAR_EXPRESSION "elements_z = 0 is outside the allowed range")
endif()
