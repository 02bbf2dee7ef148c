# Benchmarks print side-by-side figures and ratios (see docs/benchmarks.md).  Run:
#   build/release/bench/strata_bench_volume [SHARED_DATA_DIR]
get_filename_component(STRATA_SHARED_DATA_BENCH ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)
file(GLOB STRATA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${STRATA_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(strata_${name} ${src})
  target_compile_options(strata_${name} PRIVATE ${STRATA_WARNINGS})
  target_compile_definitions(strata_${name} PRIVATE STRATA_SHARED_DATA="${STRATA_SHARED_DATA_BENCH}")
  target_link_libraries(strata_${name} PRIVATE strata)
  if(name MATCHES "^bench_(render|illumination|paint)$")
    target_link_libraries(strata_${name} PRIVATE strata_render)
  endif()
  if(name STREQUAL "bench_illumination")  # its compute-shader variant of the light volume
    target_link_libraries(strata_${name} PRIVATE strata_glad)
  endif()
endforeach()

option(STRATA_BENCH_VTK "Build the VTK comparison benchmark when VTK 9 is installed" ON)
if(STRATA_BENCH_VTK)
  add_subdirectory(vtk)
endif()
