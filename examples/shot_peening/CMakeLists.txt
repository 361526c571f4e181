find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(shot_peening main.cpp)
target_link_libraries(shot_peening PRIVATE peendem::peendem peendem_project_options CLI11::CLI11
                                           tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
# The paper's scene, 2000 shots (about half a minute at most).
add_custom_target(demo COMMAND shot_peening --shots 2000 DEPENDS shot_peening VERBATIM)
