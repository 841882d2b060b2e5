# The offline runner (tools/runner) end to end on a generated sequence.
vins_add_gtest(vins_runner_test SOURCES test_offline_runner.cpp
  LIBS vins_runner vins_sim_sequence vins_test_common)
vins_add_gtest(vins_png_gray_reader_test SOURCES test_png_gray_reader.cpp
  LIBS vins_runner opencv_imgcodecs opencv_imgproc)
target_include_directories(vins_png_gray_reader_test PRIVATE ${VINS_LIBDEFLATE_INCLUDE_DIR})
target_link_libraries(vins_png_gray_reader_test PRIVATE ${VINS_LIBDEFLATE_LIBRARY})
target_compile_definitions(vins_png_gray_reader_test PRIVATE
  VINS_SHARED_DATA_DIR="${VINS_SHARED_DATA_DIR}")
# (In a cross build the emulator follows: the libraries are listed by the target's loader.)
add_test(NAME vins_run_starts_without_image_codecs
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_no_image_codecs.sh $<TARGET_FILE:vins_run>
    ${CMAKE_CROSSCOMPILING_EMULATOR})
