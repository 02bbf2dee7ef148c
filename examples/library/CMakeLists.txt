# A program of its own that uses an installed Strata (cmake --install build/release --prefix P):
#   cmake -S examples/library -B /tmp/onion -DCMAKE_PREFIX_PATH=P && cmake --build /tmp/onion
#   /tmp/onion/onion_example OUT_DIR
# The test tests/cli/test_install.cpp builds it exactly so.
cmake_minimum_required(VERSION 3.25)
project(strata_onion_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Strata 0.1 REQUIRED)
add_executable(onion_example onion.cpp)
target_link_libraries(onion_example PRIVATE Strata::render)
