# A project outside clearcert that uses the installed package, as another team would.
cmake_minimum_required(VERSION 3.25)
project(clearcert_consumer LANGUAGES CXX)
find_package(clearcert 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE clearcert::core)
