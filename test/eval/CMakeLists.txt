# Python unittest suites of scripts/vins_evaluate.py (trajectory evaluation: readers, ATE/RPE,
# the command end to end) and of scripts/vins_init_report.py (test_init_report: initialization
# metrics with injected errors) and of scripts/vins_nees.py (test_nees: covariance consistency with
# known covariances) and of scripts/vins_map_ate.py (test_map_ate: a second session scored with the
# first one's alignment) and of vins_eval.quat (test_quat: w-first quaternions without SciPy
# 1.14's scalar_first). They run with ${VINS_PYTHON}, the venv that holds evo
# (scripts/install_deps.sh). Tests needing ../shared/data report themselves skipped without it.
if(NOT DEFINED VINS_PYTHON)
  message(WARNING "VINS_PYTHON is not set: the trajectory-evaluation tests are not registered")
  return()
endif()

foreach(suite test_readers test_metrics test_cli test_init_report test_nees test_map_ate
              test_loop_check test_quat)
  add_test(NAME eval_${suite}
           COMMAND ${VINS_PYTHON} -m unittest -v ${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(eval_${suite} PROPERTIES
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;MPLBACKEND=Agg"
                       TIMEOUT 180
                       LABELS "eval;python")
endforeach()
