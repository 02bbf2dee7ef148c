file(GLOB STRATA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(strata_cli ${STRATA_CLI_SOURCES} ${STRATA_SANITIZER_DEFAULTS})
set_target_properties(strata_cli PROPERTIES OUTPUT_NAME strata RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_compile_options(strata_cli PRIVATE ${STRATA_WARNINGS})
target_link_libraries(strata_cli PRIVATE strata strata_render strata_eval CLI11::CLI11)
# strata view: a GLFW window with Dear ImGui; the frames come from strata_render (EGL).
target_link_libraries(strata_cli PRIVATE glfw PkgConfig::IMGUI strata_glad OpenGL::EGL ${CMAKE_DL_LIBS})
# One translation unit: every subcommand's file spent about 20 s of a core instantiating the same
# CLI11, nlohmann::json and standard-library templates; merged they compile in 32 s of CPU
# instead of 300 (Release, measured on the 2-core CI machine).  Precompiled headers do not share
# the instantiations, which is where the time goes.
set_target_properties(strata_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
