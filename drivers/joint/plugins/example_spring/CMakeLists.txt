# The example joint plugin: a simulated mass-spring-damper joint behind the C ABI of
# joint_plugin.h, written in C to show the ABI needs nothing else. Built into
# ${CMAKE_BINARY_DIR}/lib, where vdc-moduled's RUNPATH finds it by its bare name
# (--joint plugin:libvdc_joint_example.so:ARGS).
add_library(vdc_joint_example MODULE spring_plugin.c spring_model.c spring_args.c)
target_include_directories(vdc_joint_example PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../include)
target_link_libraries(vdc_joint_example PRIVATE m)
set_target_properties(vdc_joint_example PROPERTIES
  C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  C_VISIBILITY_PRESET hidden  # only the entry (VDC_JOINT_PLUGIN_EXPORT) is exported
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
