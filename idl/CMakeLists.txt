# DDS topics, one IDL per topic group, compiled by Cyclone DDS's idlc into the C library helisim_msgs.
idlc_generate(TARGET helisim_msgs
  FILES stamp.idl clock.idl actuators.idl vehicle_state.idl sensors.idl ranging.idl environment.idl health.idl
        contract.idl pilot.idl
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}
  WARNINGS no-implicit-extensibility)
target_link_libraries(helisim_msgs INTERFACE CycloneDDS::ddsc)
