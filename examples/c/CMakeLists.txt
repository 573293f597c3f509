# The C example built against an installed gtab (capi/install.sh --prefix DIR):
#   cmake -S examples/c -B build -DCMAKE_PREFIX_PATH=DIR && cmake --build build
cmake_minimum_required(VERSION 3.16)
project(gtab_c_example C)
find_package(gtab 0.1 REQUIRED)
add_executable(predict predict.c)
target_link_libraries(predict PRIVATE gtab::gtab m)
add_executable(predict_static predict.c)
target_link_libraries(predict_static PRIVATE gtab::gtab_static m)
