# pinbiped._core: the compiled hybrid core, built by scikit-build-core against the installed `pin` wheel.
# Compile definitions, include paths and libraries all come from the imported targets of Pinocchio's
# and eigenpy's CMake configs (cmeel prefix of the build environment): no flags of our own beyond -O2.
cmake_minimum_required(VERSION 3.22)
project(pinbiped_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
list(PREPEND CMAKE_PREFIX_PATH "${CMEEL_PREFIX}")

find_package(pinocchio REQUIRED CONFIG)
find_package(eigenpy REQUIRED CONFIG)
find_package(Threads REQUIRED)

Python3_add_library(_core MODULE WITH_SOABI src/core/bindings.cpp src/core/plant.cpp)
target_include_directories(_core PRIVATE src/core)
target_compile_definitions(_core PRIVATE PINBIPED_PIN_VERSION="${pinocchio_VERSION}")
target_link_libraries(_core PRIVATE pinocchio::pinocchio_default eigenpy::eigenpy Threads::Threads)
# the wheel's libraries sit in <site-packages>/cmeel.prefix/lib, next to <site-packages>/pinbiped/
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH OFF)
install(TARGETS _core LIBRARY DESTINATION pinbiped)
