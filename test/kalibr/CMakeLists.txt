# scripts/vins_config_from_kalibr.py: Kalibr files in its documented layout converted and read back
# through vins_config_check (value by value), and a generated sequence run through vins_run with a
# converted config. Python (the project's venv: numpy, PyYAML, and evo for vins_evaluate.py).
if(NOT DEFINED VINS_PYTHON)
  message(WARNING "VINS_PYTHON is not set: the Kalibr conversion tests are not registered")
  return()
endif()
add_test(NAME kalibr_config_from_kalibr
         COMMAND ${VINS_PYTHON} -m unittest -v test_config_from_kalibr
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(kalibr_config_from_kalibr PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;MPLBACKEND=Agg;VINS_CONFIG_CHECK=$<TARGET_FILE:vins_config_check>;VINS_RUN=$<TARGET_FILE:vins_run>;VINS_SIM_GENERATE=$<TARGET_FILE:vins_sim_generate>"
  TIMEOUT 300
  LABELS "python")
