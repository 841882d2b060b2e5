# The offline runner (tools/runner) end to end on a generated sequence.
vins_add_gtest(vins_runner_test SOURCES test_offline_runner.cpp
  LIBS vins_runner vins_sim_sequence vins_test_common)
