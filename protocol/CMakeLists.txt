# vdc_protocol: wire format of the four exchanges (pure codecs). Owned by the protocol work.
add_library(vdc_protocol INTERFACE)
target_include_directories(vdc_protocol INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_protocol INTERFACE vdc_core)
