# A tiny project that uses an installed touchcal through find_package:
#   cmake -S examples/cpp-consumer -B consumer-build -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build consumer-build
#   consumer-build/touchcal-consumer datasets/paper-fixed-camera
# (scripts/test-install does this against a temporary prefix.)
cmake_minimum_required(VERSION 3.16)
# C: PCL's config (a dependency of the static touchcal) pulls in VTK, which
# needs MPI::MPI_C on Debian 12.
project(touchcal-consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(touchcal 0.2 REQUIRED)

add_executable(touchcal-consumer main.cc)
target_link_libraries(touchcal-consumer PRIVATE touchcal::touchcal)
