# The CMake consumer of tests/install/run.sh: find_package(libparticle), one program
# linked with the shared library and one with the static one.
cmake_minimum_required(VERSION 3.16)
project(libparticle_consumer C)
find_package(libparticle 0.1 REQUIRED)
add_executable(consumer_shared consumer.c)
target_link_libraries(consumer_shared PRIVATE libparticle::libparticle m)
add_executable(consumer_static consumer.c)
target_link_libraries(consumer_static PRIVATE libparticle::static m)
