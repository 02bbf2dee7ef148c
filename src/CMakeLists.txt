# One library, one folder per stage of the paper's pipeline.
file(GLOB_RECURSE STRATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/strata/*.cpp)
add_library(strata STATIC ${STRATA_SOURCES})
target_include_directories(strata PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(strata PRIVATE ${STRATA_WARNINGS})
target_link_libraries(strata PUBLIC nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE strata_teem strata_nifti ZLIB::ZLIB PkgConfig::FFTW3 ${FFTW3_THREADS_LIBRARY} Eigen3::Eigen)
