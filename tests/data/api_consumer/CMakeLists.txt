# A user's project on the installed C++ API (tests/py/test_install.py builds it against a
# temporary prefix): find_package(haptic_vk) and the one target haptic_vk::haptic, nothing else.
cmake_minimum_required(VERSION 3.20)
project(api_consumer LANGUAGES CXX)
find_package(haptic_vk 0.1 REQUIRED)
add_executable(api_consumer main.cpp)
target_link_libraries(api_consumer PRIVATE haptic_vk::haptic)
