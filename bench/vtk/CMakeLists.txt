# The VTK comparison (issue #6): a benchmark-only dependency, built when Debian's VTK 9 is
# installed (scripts/setup --bench).  Its own directory keeps VTK's imported targets and
# variables away from the rest of the build.
find_package(VTK 9.1 QUIET COMPONENTS CommonCore CommonDataModel IOImage RenderingCore
             RenderingOpenGL2 RenderingVolume RenderingVolumeOpenGL2)
if(NOT VTK_FOUND)
  message(STATUS "VTK 9 not found: strata_bench_vtk is not built (scripts/setup --bench)")
  return()
endif()
add_executable(strata_bench_vtk bench_vtk.cpp)
target_compile_options(strata_bench_vtk PRIVATE ${STRATA_WARNINGS})
target_compile_definitions(strata_bench_vtk PRIVATE STRATA_SHARED_DATA="${STRATA_SHARED_DATA_BENCH}")
target_link_libraries(strata_bench_vtk PRIVATE strata_render ${VTK_LIBRARIES})
vtk_module_autoinit(TARGETS strata_bench_vtk MODULES ${VTK_LIBRARIES})
