# Finds xsimd 8. Debian's xsimd 8.1 package config lists `xtl` in the link interface of its
# target without defining it; when the optional xtl package is absent, an empty imported
# target stands in so that the plain name does not reach the linker as -lxtl.
include(CMakeFindDependencyMacro)
find_dependency(xsimd 8)
if(TARGET xsimd AND NOT TARGET xtl)
  get_target_property(_peendem_xsimd_links xsimd INTERFACE_LINK_LIBRARIES)
  if(_peendem_xsimd_links MATCHES "xtl")
    find_package(xtl QUIET)
    if(NOT TARGET xtl)
      add_library(xtl INTERFACE IMPORTED GLOBAL)
    endif()
  endif()
endif()
