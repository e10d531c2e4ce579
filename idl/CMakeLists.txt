# DDS topics, one IDL per topic group, compiled by Cyclone DDS's idlc into the C library helisim_msgs.
idlc_generate(TARGET helisim_msgs_idl
  FILES stamp.idl clock.idl actuators.idl vehicle_state.idl sensors.idl ranging.idl environment.idl health.idl
        contract.idl pilot.idl
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}
  WARNINGS no-implicit-extensibility)
# idlc_generate makes an INTERFACE library: each of its 15 users compiled the 10 generated .c files again. One static
# library compiles them once.
get_target_property(helisim_msgs_sources helisim_msgs_idl INTERFACE_SOURCES)
get_target_property(helisim_msgs_include helisim_msgs_idl INTERFACE_INCLUDE_DIRECTORIES)
add_library(helisim_msgs STATIC ${helisim_msgs_sources})
add_dependencies(helisim_msgs helisim_msgs_idl_generate)
target_include_directories(helisim_msgs PUBLIC ${helisim_msgs_include})
target_link_libraries(helisim_msgs PUBLIC CycloneDDS::ddsc)
