# One folder per area; each registers CTest tests with a label:
#   unit (pure, no privileges), veth, can, hil (need root), fuzz (clang build only).
include(GoogleTest)
file(GLOB _test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${_test_dirs})
  get_filename_component(_name ${d} NAME)
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt AND NOT _name STREQUAL "fuzz")
    add_subdirectory(${d})
  endif()
endforeach()
