# One test file per component; each added with one line.
function(helisim_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_definitions(${name} PRIVATE HELISIM_REFERENCE_DIR="${HELISIM_REFERENCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

helisim_test(parameters_test flight_model/parameters_test.cpp helisim_flight_model)
helisim_test(model_test flight_model/model_test.cpp helisim_flight_model)
helisim_test(no_allocation_test flight_model/no_allocation_test.cpp helisim_flight_model)
helisim_test(parameter_file_test parameter_file/parameter_file_test.cpp helisim_parameter_file)
helisim_test(trim_test analysis/trim_test.cpp helisim_analysis)
helisim_test(linearize_test analysis/linearize_test.cpp helisim_analysis)
helisim_test(reference_tables_test analysis/reference_tables_test.cpp helisim_analysis helisim_parameter_file)
helisim_test(simulate_test analysis/simulate_test.cpp helisim_analysis)
helisim_test(dataset_writer_test recorder/dataset_writer_test.cpp helisim_dataset_writer)
helisim_test(hover_controller_test hover_control/hover_controller_test.cpp helisim_hover_control)

# The command line, end to end: JSON contracts, exit statuses, bad input.
add_test(NAME cli_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.py $<TARGET_FILE:helisim>)
# An independent implementation of the linear algebra: eigenvalues and frequency responses with scipy.
add_test(NAME scipy_crosscheck COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/crosscheck/scipy_crosscheck.py $<TARGET_FILE:helisim>)
add_test(NAME scipy_crosscheck_self_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/crosscheck/scipy_crosscheck.py --self-test $<TARGET_FILE:helisim>)
# The distributed runtime: five processes over Cyclone DDS on loopback (helisim run).
add_test(NAME runtime_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/runtime/runtime_test.py $<TARGET_FILE:helisim>)
set_tests_properties(runtime_test PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
helisim_test(validation_test validation/validation_test.cpp helisim_validation)
add_executable(validation_record_writer validation/record_writer.cpp)
target_link_libraries(validation_record_writer PRIVATE helisim_validation)
add_test(NAME validate_cli_test COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/validation/validate_cli_test.py
         $<TARGET_FILE:helisim> $<TARGET_FILE:validation_record_writer>)
helisim_test(plant_no_allocation_test validation/plant_no_allocation_test.cpp helisim_validation helisim_analysis)
