cmake_minimum_required(VERSION 3.25)
project(strata VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(STRATA_WERROR "Treat warnings as errors" OFF)
option(STRATA_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(STRATA_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(STRATA_TESTS "Build the tests" ON)
option(STRATA_BENCH "Build the benchmarks" ON)

set(STRATA_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(STRATA_WERROR)
  list(APPEND STRATA_WARNINGS -Werror)
endif()

if(STRATA_FUZZ)
  # Coverage instrumentation for the library; the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(STRATA_SANITIZE)
  # GCC 12 reports false -Wmaybe-uninitialized inside libstdc++ (std::function in <regex>) when
  # the sanitizers instrument it; the release build keeps the warning as an error.
  list(APPEND STRATA_WARNINGS -Wno-maybe-uninitialized)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Sanitizer options and suppressions compiled into each executable (see the file's comment).
set(STRATA_SANITIZER_DEFAULTS "")
if(STRATA_SANITIZE OR STRATA_FUZZ)
  set(STRATA_SANITIZER_DEFAULTS ${CMAKE_SOURCE_DIR}/cmake/sanitizer_defaults.cpp)
endif()

include(GNUInstallDirs)
include(cmake/StrataDependencies.cmake)

add_subdirectory(src)
add_subdirectory(apps/strata)
include(cmake/StrataInstall.cmake)

if(STRATA_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STRATA_BENCH)
  add_subdirectory(bench)
endif()
if(STRATA_FUZZ)
  add_subdirectory(fuzz)
endif()
