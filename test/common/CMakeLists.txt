# Header-only helpers shared by the tests.
add_library(vins_test_common INTERFACE)
target_include_directories(vins_test_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vins_test_common INTERFACE Eigen3::Eigen GTest::gtest)
