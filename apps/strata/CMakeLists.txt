add_executable(strata_cli main.cpp)
set_target_properties(strata_cli PROPERTIES OUTPUT_NAME strata RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_compile_options(strata_cli PRIVATE ${STRATA_WARNINGS})
target_link_libraries(strata_cli PRIVATE strata CLI11::CLI11)
