# An out-of-tree program on the installed client library:
#   cmake -S examples/cpp -B ex -DCMAKE_PREFIX_PATH=/usr   # where asered is installed
#   cmake --build ex && ex/reduce_example DOMAIN MODEL
cmake_minimum_required(VERSION 3.22)
project(asered_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(asered 0.1 CONFIG REQUIRED)
add_executable(reduce_example reduce_example.cpp)
target_link_libraries(reduce_example PRIVATE asered::client)
