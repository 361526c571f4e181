find_package(doctest REQUIRED)

add_library(peendem_doctest_main STATIC doctest_main.cpp)
target_link_libraries(peendem_doctest_main PUBLIC doctest::doctest peendem::peendem
                                                  peendem_project_options)
target_include_directories(peendem_doctest_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})  # support/

# One executable per test file, tests/<module>/test_<name>.cpp -> test_<module>_<name>.
# A test file may need extra libraries; list them in PEENDEM_TEST_LIBS_<module>_<name>.
file(GLOB_RECURSE PEENDEM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp)
foreach(source IN LISTS PEENDEM_TEST_SOURCES)
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${source})
  get_filename_component(module ${rel} DIRECTORY)
  get_filename_component(stem ${rel} NAME_WE)
  string(REPLACE "/" "_" module "${module}")
  string(REGEX REPLACE "^test_" "" stem "${stem}")
  set(target test_${module}_${stem})
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE peendem_doctest_main ${PEENDEM_TEST_LIBS_${module}_${stem}})
  target_compile_definitions(${target} PRIVATE
    PEENDEM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  add_test(NAME ${module}.${stem} COMMAND ${target})
endforeach()

add_subdirectory(packaging)

# Each public header compiles on its own (one translation unit per header).
if(NOT PEENDEM_SANITIZE)
  file(GLOB_RECURSE PEENDEM_PUBLIC_HEADERS CONFIGURE_DEPENDS
       RELATIVE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/include/peendem/*.hpp)
  set(header_sources "")
  foreach(header IN LISTS PEENDEM_PUBLIC_HEADERS)
    if(header MATCHES "/detail/")
      continue()
    endif()
    string(MAKE_C_IDENTIFIER "${header}" stem)
    set(source ${CMAKE_CURRENT_BINARY_DIR}/headers/${stem}.cpp)
    file(CONFIGURE OUTPUT ${source} CONTENT "#include <${header}>\n#include <${header}>\n")
    list(APPEND header_sources ${source})
  endforeach()
  add_library(peendem_headers_alone OBJECT ${header_sources})
  target_link_libraries(peendem_headers_alone PRIVATE peendem::peendem peendem_project_options)
endif()
