# vdc_station: an operator station on the bus (vdc-scan, vdc-ctl): discovery, descriptor read,
# DIAGNOSTICS and one state command, as request/answer exchanges over any drv::Transport. It
# changes nothing on a module unless asked to send a state command (docs/operator-tools.md).
add_library(vdc_station STATIC src/station.cpp src/open_station.cpp src/module_text.cpp)
target_include_directories(vdc_station PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_station PUBLIC vdc_protocol vdc_transport vdc_eth vdc_can vdc_robot vdc_rt)
