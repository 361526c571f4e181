# ctest -P script: the README's embedding example must be tests/packaging/consumer/main.cpp.
file(READ ${README} readme)
file(READ ${SNIPPET} snippet)
string(FIND "${readme}" "<!-- embed:begin -->\n```cpp\n${snippet}```\n<!-- embed:end -->" at)
if(at EQUAL -1)
  message(FATAL_ERROR "README.md's embedding example differs from ${SNIPPET}")
endif()
