# A project outside mpog built against an installed mpog (tests/ops/export.sh):
#   cmake -S tests/export_consumer -B B -DCMAKE_PREFIX_PATH=PREFIX && cmake --build B && B/consumer
# It uses the installed package only: find_package(mpog), the mpog:: targets, <mpog/...> headers.
cmake_minimum_required(VERSION 3.25)
project(mpog_export_consumer LANGUAGES CXX)

# The version asked for (the test also asks for 0.2, which a 0.1 package must refuse).
set(MPOG_WANTED 0.1 CACHE STRING "the mpog version to ask find_package for")
find_package(mpog ${MPOG_WANTED} REQUIRED)
message(STATUS "consumer: mpog ${mpog_VERSION} from ${mpog_DIR}")

add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE mpog::planner mpog::merge mpog::vesc_client)
