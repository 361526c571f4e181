find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(shot_peening main.cpp)
# examples/common: the scene options shared with peen_to_fem, the gnuplot helper.
target_include_directories(shot_peening PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../common)
target_link_libraries(shot_peening PRIVATE peendem::peendem peendem_project_options CLI11::CLI11
                                           tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
# The paper's scene, 2000 shots (about half a minute at most).
add_custom_target(demo COMMAND shot_peening --shots 2000 DEPENDS shot_peening VERBATIM)

# Smoke tests of the command-line contract (only when peendem's tests are on).
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_json COMMAND shot_peening --shots 20 --json)
  set_tests_properties(examples.shot_peening_json PROPERTIES
    PASS_REGULAR_EXPRESSION "\"shots_emitted\":20[,}]")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/unknown_key.toml "velocity = 80.0\nbogus = 1\n")
  add_test(NAME examples.shot_peening_unknown_key
           COMMAND shot_peening ${CMAKE_CURRENT_BINARY_DIR}/unknown_key.toml --shots 5)
  set_tests_properties(examples.shot_peening_unknown_key PROPERTIES WILL_FAIL TRUE)
  add_test(NAME examples.shot_peening_bad_value COMMAND shot_peening --angle 120 --shots 5)
  set_tests_properties(examples.shot_peening_bad_value PROPERTIES WILL_FAIL TRUE)
  # The same two runs again, checking that the message names the key.
  add_test(NAME examples.shot_peening_unknown_key_message
           COMMAND shot_peening ${CMAKE_CURRENT_BINARY_DIR}/unknown_key.toml --shots 5)
  set_tests_properties(examples.shot_peening_unknown_key_message PROPERTIES
    PASS_REGULAR_EXPRESSION "unknown key 'bogus'")
  add_test(NAME examples.shot_peening_bad_value_message COMMAND shot_peening --angle 120 --shots 5)
  set_tests_properties(examples.shot_peening_bad_value_message PROPERTIES
    PASS_REGULAR_EXPRESSION "angle = 120 is outside the allowed range")
endif()
# Without shot-shot contacts a normal jet hits the face at exactly the emitted speed.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_no_shot_shot COMMAND shot_peening --shots 30 --no-shot-shot --json)
  set_tests_properties(examples.shot_peening_no_shot_shot PROPERTIES
    PASS_REGULAR_EXPRESSION "\"fraction_impacts_ge_90pct_vi\":1\\.0.*\"mean_impact_velocity_m_s\":100\\.0,.*\"shot_target_collisions\":30,")
endif()
# The ballistic jumps of multi-rate stepping can be turned off (flag and TOML key), and the
# summary says so; the key takes a boolean only.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_no_ballistic_jumps
           COMMAND shot_peening --shots 50 --no-ballistic-jumps --json)
  set_tests_properties(examples.shot_peening_no_ballistic_jumps PROPERTIES
    PASS_REGULAR_EXPRESSION "\"ballistic_jumps\":false.*\"multi_rate\":32,")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/jumps_not_bool.toml "ballistic_jumps = 1\n")
  add_test(NAME examples.shot_peening_jumps_not_bool
           COMMAND shot_peening ${CMAKE_CURRENT_BINARY_DIR}/jumps_not_bool.toml --shots 5)
  set_tests_properties(examples.shot_peening_jumps_not_bool PROPERTIES
    PASS_REGULAR_EXPRESSION "ballistic_jumps: expected true or false, got integer")
endif()
# Resolved shot-target contacts take a chosen number of steps (flag and TOML key, 0 = off), the
# summary says so and counts them (none with 0), and a count below 8 is refused with the key's
# name and range.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_resolved_steps
           COMMAND shot_peening --shots 50 --resolved-steps 16 --json)
  set_tests_properties(examples.shot_peening_resolved_steps PROPERTIES
    PASS_REGULAR_EXPRESSION "\"resolved_target_impacts\":[1-9][0-9]*,.*\"resolved_steps\":16,")
  add_test(NAME examples.shot_peening_resolved_steps_off
           COMMAND shot_peening --shots 50 --resolved-steps 0 --json)
  set_tests_properties(examples.shot_peening_resolved_steps_off PROPERTIES
    PASS_REGULAR_EXPRESSION "\"resolved_target_impacts\":0,.*\"resolved_steps\":0,")
  add_test(NAME examples.shot_peening_resolved_steps_range
           COMMAND shot_peening --shots 5 --resolved-steps 4)
  set_tests_properties(examples.shot_peening_resolved_steps_range PROPERTIES
    PASS_REGULAR_EXPRESSION "resolved_steps = 4 is outside the allowed range \\[8, 100000\\]")
endif()
# --out DIR --plots: coverage.csv, the coverage map and the gnuplot PNGs; the angle study script.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_plots
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:shot_peening>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/plots -P ${CMAKE_CURRENT_SOURCE_DIR}/plots_test.cmake)
  add_test(NAME examples.shot_peening_same_summary_with_out
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:shot_peening>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/same_summary
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/same_summary_test.cmake)
  add_test(NAME examples.shot_peening_plots_need_out COMMAND shot_peening --shots 5 --plots)
  set_tests_properties(examples.shot_peening_plots_need_out PROPERTIES
    PASS_REGULAR_EXPRESSION "plots: needs an output directory")
  add_test(NAME examples.shot_peening_angle_study
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/angle_study.sh $<TARGET_FILE:shot_peening>
                   ${CMAKE_CURRENT_BINARY_DIR}/angle_study 100 45 90)
  set_tests_properties(examples.shot_peening_angle_study PROPERTIES
    PASS_REGULAR_EXPRESSION "angle_study: (wrote|gnuplot not found)")
endif()
# Leak check (issue: reliability): in the ASan build (PEENDEM_SANITIZE) LeakSanitizer runs at
# exit; 2000 shots of the paper's scene must end with exit code 0 (a leak makes it non-zero).
if(PEENDEM_BUILD_TESTS AND PEENDEM_SANITIZE)
  add_test(NAME shot_peening.leak COMMAND shot_peening --shots 2000 --json)
  set_tests_properties(shot_peening.leak PROPERTIES
    ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1" TIMEOUT 1800)
endif()
# A part from STL as the target: the default cube as 12 triangles; a malformed file names its line.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_target_stl
           COMMAND shot_peening --shots 60 --json --target-stl ${CMAKE_CURRENT_SOURCE_DIR}/cube_30mm.stl)
  set_tests_properties(examples.shot_peening_target_stl PROPERTIES
    PASS_REGULAR_EXPRESSION "\"target\":\"triangle mesh.*\"shot_target_collisions\":[1-9][0-9]*,")
  add_test(NAME examples.shot_peening_target_stl_malformed
           COMMAND shot_peening --shots 5 --target-stl
                   ${PROJECT_SOURCE_DIR}/tests/data/geometry/tetrahedron_missing_vertex.stl)
  set_tests_properties(examples.shot_peening_target_stl_malformed PROPERTIES
    PASS_REGULAR_EXPRESSION "tetrahedron_missing_vertex.stl: line 20: expected 'vertex'")
  # A directory for a file (the scene fuzzer's find, target_stl = '.'): a message, not a crash.
  add_test(NAME examples.shot_peening_target_stl_directory
           COMMAND shot_peening --shots 5 --target-stl ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(examples.shot_peening_target_stl_directory PROPERTIES
    PASS_REGULAR_EXPRESSION "shot_peening: error: .*: is a directory, not a file")
  add_test(NAME examples.shot_peening_scene_directory
           COMMAND shot_peening ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(examples.shot_peening_scene_directory PROPERTIES
    PASS_REGULAR_EXPRESSION "cannot be read \\(is a directory, not a file\\)")
endif()
# The shot size: reported in the JSON settings; a negative one exits 2 naming shot_diameter.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_shot_diameter_json
           COMMAND shot_peening --shots 20 --shot-diameter 0.4e-3 --json)
  set_tests_properties(examples.shot_peening_shot_diameter_json PROPERTIES
    PASS_REGULAR_EXPRESSION "\"shot_diameter\":0\\.0004[,}]")
  add_test(NAME examples.shot_peening_shot_diameter_negative
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:shot_peening> "-DARGS=--shots;5;--shot-diameter;-1"
                   -DRC=2 "-DMESSAGE=shot_diameter = -1 is outside the allowed range \\(5e-05, 0.005\\]"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/error_test.cmake)
endif()
# A scene file with a non-ASCII key (toml++ 3.3 would reach undefined behaviour) is rejected by line.
if(PEENDEM_BUILD_TESTS)
  add_test(NAME examples.shot_peening_non_ascii_key
           COMMAND shot_peening --shots 5
                   ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/scene_toml/known_tomlplusplus_190_bare_unicode_key.toml)
  set_tests_properties(examples.shot_peening_non_ascii_key PROPERTIES
    PASS_REGULAR_EXPRESSION "known_tomlplusplus_190_bare_unicode_key.toml:[0-9]+: non-ASCII character outside a string or comment")
endif()
