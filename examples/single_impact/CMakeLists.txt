find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(single_impact main.cpp)
target_link_libraries(single_impact PRIVATE peendem::peendem peendem_project_options CLI11::CLI11
                                            nlohmann_json::nlohmann_json)
