# Packaging is tested, not claimed: install peendem into a prefix inside the build tree, then
# configure and build a consumer against it with find_package, and another with add_subdirectory.
set(prefix ${CMAKE_BINARY_DIR}/packaging/prefix)
add_test(NAME packaging.install
  COMMAND ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${prefix})
set_tests_properties(packaging.install PROPERTIES FIXTURES_SETUP peendem_installed)

add_test(NAME packaging.find_package
  COMMAND ${CMAKE_CTEST_COMMAND}
    --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_BINARY_DIR}/packaging/find_package
    --build-generator ${CMAKE_GENERATOR}
    --build-options -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
    --test-command consumer)
set_tests_properties(packaging.find_package PROPERTIES FIXTURES_REQUIRED peendem_installed)

add_test(NAME packaging.add_subdirectory
  COMMAND ${CMAKE_CTEST_COMMAND}
    --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_BINARY_DIR}/packaging/add_subdirectory
    --build-generator ${CMAKE_GENERATOR}
    --build-options -DPEENDEM_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DCMAKE_BUILD_TYPE=Release
    --test-command consumer)

add_test(NAME packaging.readme
  COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md
          -DSNIPPET=${CMAKE_CURRENT_SOURCE_DIR}/consumer/main.cpp
          -P ${PROJECT_SOURCE_DIR}/cmake/check_readme_snippet.cmake)
