# A tiny solver that embeds peendem: by find_package from an install prefix, or, when
# PEENDEM_SOURCE_DIR is given, by add_subdirectory of a source tree.
cmake_minimum_required(VERSION 3.25)
project(peendem_consumer LANGUAGES CXX)
if(PEENDEM_SOURCE_DIR)
  add_subdirectory(${PEENDEM_SOURCE_DIR} peendem)
else()
  find_package(peendem CONFIG REQUIRED)
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE peendem::peendem)
