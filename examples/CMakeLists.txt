# Written from docs/contract.md alone: an outside controller in C against Cyclone DDS and the IDL (helisim_msgs),
# flown by tests/runtime/outside_participant_test.py as the controller of `helisim run --without controller`.
add_executable(helisim-example-controller outside_controller/outside_controller.c)
target_link_libraries(helisim-example-controller PRIVATE helisim_msgs m)
set_target_properties(helisim-example-controller PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HELISIM_BIN_DIR})
