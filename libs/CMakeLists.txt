# Pure libraries: no DDS, no file I/O.
add_subdirectory(flight_model)
add_subdirectory(parameter_file)
add_subdirectory(analysis)
add_subdirectory(hover_control)
add_subdirectory(validation)
