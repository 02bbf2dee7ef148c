file(GLOB STRATA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(strata_cli ${STRATA_CLI_SOURCES} ${STRATA_SANITIZER_DEFAULTS})
set_target_properties(strata_cli PROPERTIES OUTPUT_NAME strata RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_compile_options(strata_cli PRIVATE ${STRATA_WARNINGS})
target_link_libraries(strata_cli PRIVATE strata strata_render strata_eval CLI11::CLI11)
# strata view: a GLFW window with Dear ImGui; the frames come from strata_render (EGL).
target_link_libraries(strata_cli PRIVATE glfw PkgConfig::IMGUI strata_glad OpenGL::EGL ${CMAKE_DL_LIBS})
